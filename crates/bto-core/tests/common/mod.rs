// Shared helpers for the core's tests (included with `mod common;`).
#![allow(dead_code)]

pub mod cloud;
pub mod grid;
