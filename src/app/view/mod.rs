//! The view plugins: rendering, camera, panel and screenshots. They read
//! the simulation's state and send its messages; nothing here is needed
//! to plan or fly.

pub mod camera;
pub mod ground_viz;
pub mod points;
pub mod replay;
pub mod screenshot;
pub mod sensing_viz;
pub mod surroundings;
pub mod ui;
pub mod vehicle_viz;
pub mod viz;
