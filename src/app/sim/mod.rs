//! The simulation plugins: what runs without a window (the headless runner
//! and the tests use exactly these).

pub mod caches;
pub mod cloud;
pub mod editor;
pub mod planning;
pub mod scenario;
pub mod vehicle;
pub mod verdict;
