//! A planned mission as autopilots read it, in WGS84: QGroundControl's
//! `.plan` (JSON), ArduPilot's `QGC WPL 110` text, and GeoJSON for maps;
//! and the way back, so that a mission file (ours or made elsewhere) can be
//! flown in the simulator.
//!
//! Formats, as documented by QGroundControl ("Plan File Format",
//! <https://docs.qgroundcontrol.com/master/en/qgc-dev-guide/file_formats/plan.html>),
//! ArduPilot ("File Formats", <https://mavlink.io/en/file_formats/>) and
//! RFC 7946 (GeoJSON: `[longitude, latitude, altitude]`, counter-clockwise
//! exterior rings). MAVLink command numbers from the MAVLink common set.
//!
//! Altitudes are relative to home (MAV_FRAME_GLOBAL_RELATIVE_ALT, 3) by
//! default: home and every item take their heights from the same cloud,
//! so whatever its vertical datum (ellipsoidal or above sea level), it
//! cancels out. AMSL (frame 0) only when the cloud's vertical datum is
//! known to be orthometric (e.g. NAP in EPSG:7415). Never both in one file.

mod build;
mod formats;
mod model;
mod route;

pub use build::*;
pub use formats::*;
pub use model::*;
pub use route::*;
