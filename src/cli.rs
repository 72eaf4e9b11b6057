//! Command-line interface (clap derive). Exit codes: 0 = success (a path
//! was found), 1 = no path within the budget, 2 = bad input.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

#[derive(Parser, Debug)]
#[command(name = "bto-sim", version, about = "BTO-RRT path planning on 2D maps and 3D point clouds")]
pub struct Cli {
    /// Without a subcommand, the desktop app opens the default scene.
    #[command(subcommand)]
    pub command: Option<Command>,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Plan a path on a 2D map (BMP/PNG) or a point cloud (LAS/LAZ/PLY).
    Plan(Box<PlanArgs>),
    /// Reproduce the paper's 2D experiments on all maps against the baselines.
    Bench(BenchArgs),
    /// Point count, bounds, attributes, density and suggested parameters of a cloud.
    Analyze(AnalyzeArgs),
    /// Generate a procedural city cloud (LAS, LAZ or PLY) for tests and scale runs.
    GenCity(GenCityArgs),
    /// Convert clouds: to COPC (`out.copc.laz`, or --copc), LAS/LAZ or PLY.
    /// Several inputs (files, folders, quoted globs) are merged.
    Convert(ConvertArgs),
    /// Open the desktop app (the default without a subcommand).
    Gui(GuiArgs),
    /// Run scenarios to their verdict without a window (exit 0 all met
    /// their [expect], 1 some missed it, 2 bad input).
    Headless(HeadlessArgs),
    /// Fly a mission file (.plan, .waypoints) over a scanned cloud as the
    /// autopilot would, and judge it like a headless scenario.
    Fly(FlyArgs),
    /// The headless runner's real-time factor per scenario: a first run,
    /// then runs in the same app as a campaign's job flies them, and where
    /// a step's time goes (a Markdown table on stdout).
    Speed(SpeedArgs),
    /// Work with headless reports.
    Report {
        #[command(subcommand)]
        command: ReportCommand,
    },
}

#[derive(Subcommand, Debug)]
pub enum ReportCommand {
    /// Combine the reports of several shards into one.
    Merge(MergeArgs),
}

#[derive(Args, Debug, Clone)]
pub struct HeadlessArgs {
    /// Scenario files (TOML), or folders of them.
    #[arg(required = true)]
    pub scenarios: Vec<PathBuf>,
    /// Write the JSON report here.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Write a JUnit XML file here (one test case per scenario).
    #[arg(long)]
    pub junit: Option<PathBuf>,
    /// Run this many scenarios in parallel, each in its own app.
    #[arg(long, default_value_t = 1)]
    pub jobs: usize,
    /// Write one telemetry CSV per scenario into this folder.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Run only the K-th of N deterministic slices of the (scenario, run)
    /// list: a campaign's runs spread over the shards.
    #[arg(long)]
    pub shard: Option<String>,
    /// Runs of every campaign (overrides `[campaign] runs`; scenarios
    /// without a `[campaign]` run once).
    #[arg(long)]
    pub runs: Option<usize>,
    /// Draw each campaign's figure into this folder (`<stem>-campaign.png`:
    /// success rate against a swept value with its intervals, and a
    /// histogram of minimum clearance).
    #[arg(long)]
    pub plots: Option<PathBuf>,
    /// Give up on a scenario after this many seconds of wall time.
    #[arg(long, default_value_t = 900.0)]
    pub wall_limit: f64,
    /// Export each planned scenario's mission into this folder
    /// (`<stem>.plan`, with the scenario's `[export]` settings).
    #[arg(long)]
    pub mission: Option<PathBuf>,
    /// Record each scenario as MCAP into this folder (`<stem>.mcap`, for
    /// Foxglove, or a rosbag2 folder `<stem>/` with `--mcap-profile ros2`;
    /// a campaign: `<stem>-run<K>` for its failed runs and its worst one).
    #[arg(long)]
    pub mcap: Option<PathBuf>,
    /// The recording's profile: `foxglove` (one `.mcap` file of Foxglove's
    /// protobuf messages) or `ros2` (a rosbag2 folder of CDR messages, for
    /// `ros2 bag play`).
    #[arg(long, value_enum, default_value = "foxglove", requires = "mcap")]
    pub mcap_profile: McapProfile,
    /// Serve the run live over the Foxglove WebSocket protocol while it
    /// runs (Foxglove: "Open connection", ws://HOST:PORT). Without an
    /// address, 127.0.0.1:8765 (loopback only).
    #[arg(long, value_name = "HOST:PORT", num_args = 0..=1,
          default_missing_value = crate::report::recording::live::DEFAULT_ADDRESS)]
    pub foxglove: Option<String>,
    /// With --foxglove: simulate at this many times real time, so that the
    /// view shows the flight as it would happen (default 1).
    #[arg(long, default_value_t = 1.0, requires = "foxglove")]
    pub foxglove_speed: f64,
}

#[derive(Args, Debug, Clone)]
pub struct FlyArgs {
    /// The mission file: .plan (QGroundControl) or .waypoints (QGC WPL 110).
    pub mission: PathBuf,
    /// The scanned area (LAS/LAZ/PLY; more tiles with more --cloud).
    #[arg(long, required = true)]
    pub cloud: Vec<PathBuf>,
    /// The cloud's coordinate system where it names none: EPSG:<code>.
    #[arg(long)]
    pub crs: Option<String>,
    /// The vehicle: quadrotor (default; rover for a rover mission).
    #[arg(long, value_parser = parse_vehicle)]
    pub vehicle: Option<bto_core::vehicle::VehicleKind>,
    /// Write the JSON report here.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Write the flight's telemetry CSV into this folder.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Record the flight as MCAP into this file (for Foxglove), or with
    /// `--mcap-profile ros2` into this rosbag2 folder.
    #[arg(long)]
    pub mcap: Option<PathBuf>,
    /// The recording's profile: `foxglove` (one `.mcap` file of Foxglove's
    /// protobuf messages) or `ros2` (a rosbag2 folder of CDR messages, for
    /// `ros2 bag play`).
    #[arg(long, value_enum, default_value = "foxglove", requires = "mcap")]
    pub mcap_profile: McapProfile,
}

#[derive(Args, Debug, Clone)]
pub struct MergeArgs {
    /// Reports written by `bto-sim headless --report`.
    #[arg(required = true)]
    pub reports: Vec<PathBuf>,
    /// Write the merged JSON here (default: standard output).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write a JUnit XML file of the merged report.
    #[arg(long)]
    pub junit: Option<PathBuf>,
}

#[derive(Args, Debug, Default, Clone)]
pub struct GuiArgs {
    /// Scenario file (TOML); default: the built-in Delft scene.
    pub scenario: Option<PathBuf>,
    /// Use this cloud instead of the scenario's.
    #[arg(long)]
    pub cloud: Option<PathBuf>,
    /// The cloud's linear units where its file does not say: metre, foot,
    /// us-foot, or horizontal,vertical (the scenario's `units`).
    #[arg(long)]
    pub units: Option<String>,
    /// Save a screenshot here once the scene has loaded and planning ended, then exit.
    #[arg(long)]
    pub screenshot: Option<PathBuf>,
    /// Frames to render after that before the screenshot.
    #[arg(long, default_value_t = 10)]
    pub after_frames: u32,
    /// With a vehicle: take the screenshot once it has flown this many
    /// simulated seconds (or its run ended).
    #[arg(long)]
    pub after_sim_seconds: Option<f64>,
    /// Measure frames per second over this many frames, print, exit.
    #[arg(long)]
    pub fps_frames: Option<u32>,
    /// Start with the solid-building layer shown.
    #[arg(long)]
    pub show_solid: bool,
    /// Start with the camera following the vehicle (C toggles it).
    #[arg(long)]
    pub follow: bool,
    /// With --follow: hold the camera at this yaw and pitch (radians) and
    /// distance (m) from the vehicle, e.g. "2.4,0.35,30" (for screenshots).
    #[arg(long, value_name = "YAW,PITCH,DISTANCE")]
    pub view: Option<String>,
    /// Window size, e.g. 1280x720.
    #[arg(long, default_value = "1280x720")]
    pub size: String,
    /// With --screenshot/--fps-frames: give up after this many seconds.
    #[arg(long, default_value_t = 600.0)]
    pub timeout: f64,
    /// Replay a recorded run of a headless report (JSON): its scenario
    /// (the first that missed its [expect], else the first) flown again
    /// exactly, with a timeline.
    #[arg(long, conflicts_with_all = ["scenario", "cloud"])]
    pub replay: Option<PathBuf>,
    /// With --replay: which run of a campaign (default: its first failed run).
    #[arg(long, requires = "replay")]
    pub run: Option<u64>,
    /// Record each run the app simulates as MCAP when it ends: the first
    /// to this file (a rosbag2 folder with `--mcap-profile ros2`), later
    /// ones beside it as `<stem>-2.mcap`, ...
    #[arg(long, value_name = "FILE.mcap")]
    pub record: Option<PathBuf>,
    /// The recording's profile: `foxglove` or `ros2`.
    #[arg(long, value_enum, default_value = "foxglove", requires = "record")]
    pub mcap_profile: McapProfile,
    /// Serve the run live over the Foxglove WebSocket protocol while it
    /// runs (Foxglove: "Open connection", ws://HOST:PORT). Without an
    /// address, 127.0.0.1:8765 (loopback only).
    #[arg(long, value_name = "HOST:PORT", num_args = 0..=1,
          default_missing_value = crate::report::recording::live::DEFAULT_ADDRESS)]
    pub foxglove: Option<String>,
}

/// Mission export: waypoints an autopilot flies, in WGS84 (the scenario's
/// `[export]`).
#[derive(Args, Debug, Clone, Default)]
pub struct MissionOptions {
    /// Export the planned mission: .plan (QGroundControl), .waypoints
    /// (ArduPilot's QGC WPL 110) or .geojson (maps), by its extension.
    #[arg(long)]
    pub mission: Option<PathBuf>,
    /// The autopilot: px4 or ardupilot.
    #[arg(long, value_parser = parse_firmware)]
    pub firmware: Option<crate::mission::export::Firmware>,
    /// The autopilot's acceptance radius, m (corners it cuts are checked).
    #[arg(long)]
    pub acceptance: Option<f64>,
    /// At the goal: land, loiter or rtl.
    #[arg(long, value_parser = parse_at_goal)]
    pub at_goal: Option<crate::mission::export::AtGoal>,
    /// Altitudes: relative (to home, the default) or amsl (orthometric datums only).
    #[arg(long, value_parser = parse_altitude)]
    pub altitude: Option<crate::mission::export::AltitudeRef>,
}

fn parse_firmware(s: &str) -> Result<crate::mission::export::Firmware, String> {
    serde_plain(s, "px4 or ardupilot")
}
fn parse_at_goal(s: &str) -> Result<crate::mission::export::AtGoal, String> {
    serde_plain(s, "land, loiter or rtl")
}
fn parse_altitude(s: &str) -> Result<crate::mission::export::AltitudeRef, String> {
    serde_plain(s, "relative or amsl")
}
/// A lower-case word as the scenario file writes it.
fn serde_plain<T: serde::de::DeserializeOwned>(s: &str, expected: &str) -> Result<T, String> {
    T::deserialize(serde::de::value::StrDeserializer::<serde::de::value::Error>::new(s))
        .map_err(|_| format!("'{s}': expected {expected}"))
}

/// Cloud loading, filtering and obstacle-model options (plan and analyze).
#[derive(Args, Debug, Clone, Default)]
pub struct CloudOptions {
    /// Safe distance in metres (default: from the density analysis).
    #[arg(long)]
    pub safe: Option<f64>,
    /// Vehicle radius in metres, added to the safe distance.
    #[arg(long, default_value_t = 0.0)]
    pub vehicle_radius: f64,
    /// Planning volume above the highest point, metres.
    #[arg(long, default_value_t = bto_core::scene::DEFAULT_HEADROOM)]
    pub headroom: f64,
    /// Upper limit of the planning volume, in the file's z (e.g. street-level flight).
    #[arg(long)]
    pub max_altitude: Option<f64>,
    /// Obstacle model: points, solid (buildings as solid columns) or auto.
    #[arg(long, default_value = "auto")]
    pub obstacles: bto_core::scene::ObstacleChoice,
    /// Surface-model cell size in metres (default: half the safe distance).
    #[arg(long)]
    pub solid_resolution: Option<f64>,
    /// Unclassified clouds: height above ground that makes a cell a roof.
    #[arg(long, default_value_t = bto_core::scene::DEFAULT_HEIGHT_THRESHOLD)]
    pub height_threshold: f64,
    /// Crop to a box in file coordinates: xmin,ymin,zmin,xmax,ymax,zmax.
    #[arg(long, allow_hyphen_values = true)]
    pub crop: Option<String>,
    /// Only the points in this rectangle of file coordinates:
    /// x0,y0,x1,y1 (all heights), or `all`. COPC files decode only the
    /// octree nodes it meets; other files are read whole and cut. `plan`
    /// on a COPC file defaults to the start-goal corridor.
    #[arg(long, allow_hyphen_values = true)]
    pub region: Option<String>,
    /// Voxel-grid downsample to this voxel size (metres).
    #[arg(long)]
    pub voxel: Option<f64>,
    /// Drop points of these classes before planning (e.g. 7,18 noise).
    #[arg(long, value_delimiter = ',')]
    pub drop_class: Vec<u8>,
    /// Statistical outlier removal: k,std_factor (e.g. 8,3).
    #[arg(long)]
    pub outliers: Option<String>,
    /// The cloud's linear units, overriding what the file states or
    /// supplying what it lacks: metre, foot or us-foot, or
    /// horizontal,vertical (e.g. us-foot,metre). Positions stay in the
    /// file's units; lengths and speeds are metres.
    #[arg(long)]
    pub units: Option<String>,
    /// The cloud's coordinate system where its file names none (or names
    /// it wrongly), for mission export: EPSG:<code>, e.g. EPSG:7415 (RD New
    /// + NAP), EPSG:2056, EPSG:32617 (the scenario's `crs`).
    #[arg(long)]
    pub crs: Option<String>,
}

impl CloudOptions {
    /// `--units`, parsed (empty: the file decides).
    pub fn units_override(&self) -> Result<bto_core::cloud::UnitsOverride, CliError> {
        parse_units(self.units.as_deref())
    }
}

#[derive(Args, Debug)]
#[command(allow_negative_numbers = true)]
pub struct AnalyzeArgs {
    /// The cloud (.las, .laz, .ply).
    pub cloud: PathBuf,
    /// `rover`: also build the rover's drivable-ground grid, report it, and
    /// draw it with --plot (blocked cells by reason, the components).
    #[arg(long, default_value = "none", value_parser = parse_vehicle)]
    pub vehicle: bto_core::vehicle::VehicleKind,
    #[command(flatten)]
    pub cloud_opts: CloudOptions,
    #[command(flatten)]
    pub output: OutputOptions,
}

#[derive(Args, Debug)]
pub struct ConvertArgs {
    /// Input clouds, then the output file (the last path).
    #[arg(required = true, num_args = 2..)]
    pub paths: Vec<PathBuf>,
    /// Write COPC to the .laz output even if its name does not end in .copc.laz.
    #[arg(long)]
    pub copc: bool,
    /// The inputs' linear units where their files do not say (or say
    /// wrongly): metre, foot, us-foot, or horizontal,vertical.
    #[arg(long)]
    pub units: Option<String>,
}

impl ConvertArgs {
    pub fn units_override(&self) -> Result<bto_core::cloud::UnitsOverride, CliError> {
        parse_units(self.units.as_deref())
    }
}

/// `--units`, parsed (absent: the file decides).
pub fn parse_units(text: Option<&str>) -> Result<bto_core::cloud::UnitsOverride, CliError> {
    match text {
        None => Ok(Default::default()),
        Some(t) => bto_core::cloud::UnitsOverride::parse(t).map_err(|e| CliError::bad(format!("--{e}"))),
    }
}

#[derive(Args, Debug)]
#[command(allow_negative_numbers = true)]
pub struct GenCityArgs {
    /// Output file (.las, .laz or .ply; .copc.laz writes COPC).
    #[arg(long)]
    pub out: PathBuf,
    /// Write COPC (cloud-optimised LAZ, read by octree node) to the .laz output.
    #[arg(long)]
    pub copc: bool,
    /// Extent in metres: x,y (at least 168,168).
    #[arg(long, default_value = "168,168")]
    pub size: String,
    /// Point spacing on ground and roofs, metres.
    #[arg(long)]
    pub spacing: Option<f64>,
    /// Aim for about this many points (sets the spacing).
    #[arg(long)]
    pub points: Option<usize>,
    /// Sample facades too (otherwise buildings are hollow, like airborne scans).
    #[arg(long)]
    pub facades: bool,
    /// Width of the narrow street, metres.
    #[arg(long, default_value_t = 4.0)]
    pub narrow_street: f64,
    /// Width of the covered passage (tunnel), metres.
    #[arg(long, default_value_t = 6.0)]
    pub tunnel_width: f64,
    /// Raise the blocks and a 2.5 m pavement around them this much above
    /// the road (kerbs), metres; 0: flat streets.
    #[arg(long, default_value_t = 0.0)]
    pub kerb: f64,
    /// Normal noise on the ground's heights (σ), metres.
    #[arg(long, default_value_t = 0.0)]
    pub ground_noise: f64,
    /// Put a building around a closed courtyard in block (2, 2).
    #[arg(long)]
    pub courtyard: bool,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Also write the layout (buildings, street, tunnel) as JSON.
    #[arg(long)]
    pub layout: Option<PathBuf>,
    /// Write the file in these units (the same city, coordinates divided by
    /// the unit's length), stated by GeoTIFF keys: metre, foot, us-foot,
    /// or horizontal,vertical.
    #[arg(long)]
    pub units: Option<String>,
    /// State the units by a WKT coordinate system (LAS 1.4) instead of
    /// GeoTIFF keys.
    #[arg(long, requires = "units")]
    pub wkt: bool,
}

/// Options shared by everything that plans.
#[derive(Args, Debug, Clone)]
pub struct PlanOptions {
    /// Planner: bto, rrt, birrt, rrt-connect, rrt-star.
    #[arg(long, default_value = "bto")]
    pub planner: bto_core::PlannerKind,
    /// Seed of the random number generator (same seed, same path).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Step size (maximum tree edge length).
    #[arg(long)]
    pub step: Option<f64>,
    /// Tree-connection threshold.
    #[arg(long)]
    pub threshold: Option<f64>,
    /// Iteration budget of the core planner (RRT* runs exactly this many).
    #[arg(long)]
    pub max_iters: Option<usize>,
    /// Wall-clock budget of the core planner, in seconds.
    #[arg(long)]
    pub time_limit: Option<f64>,
    /// Up-sample iterations.
    #[arg(long, default_value_t = 1000)]
    pub upsample_iters: usize,
    /// BTO-RRT: probability of a random sample even when unblocked.
    #[arg(long, default_value_t = 0.0)]
    pub random_prob: f64,
    /// Baselines: goal-bias probability.
    #[arg(long, default_value_t = 0.05)]
    pub goal_bias: f64,
    /// Run the three optimisation steps for the baselines as well.
    #[arg(long)]
    pub optimize: bool,
    /// Spacing of the collision-checked spline samples (default: 0.1 on
    /// 2D maps).
    #[arg(long)]
    pub spline_spacing: Option<f64>,
    /// Up-sample with the paper's uniform pairs only (default: uniform and
    /// local pairs, adapting to their acceptance rate).
    #[arg(long)]
    pub upsample_uniform: bool,
    /// Down-sample the up-sampled path once more before the spline (fewer
    /// key points; the spline may then swing wider).
    #[arg(long)]
    pub trim_key_points: bool,
    /// BTO-RRT's anytime mode: 4 independent searches, each going on 100
    /// iterations after its first join and keeping its cheapest join; the 2
    /// shortest after down-sampling are up-sampled and the better one wins.
    #[arg(long)]
    pub anytime: bool,
    /// Anytime searches (implies --anytime).
    #[arg(long)]
    pub anytime_restarts: Option<usize>,
    /// Iterations each anytime search continues after its first join
    /// (implies --anytime).
    #[arg(long)]
    pub anytime_iters: Option<usize>,
    /// Anytime candidates that are up-sampled (implies --anytime).
    #[arg(long)]
    pub anytime_best: Option<usize>,
}

impl PlanArgs {
    /// The map(s) as one name for reports and errors.
    pub fn map_name(&self) -> String {
        self.map.iter().map(|m| m.display().to_string()).collect::<Vec<_>>().join(" + ")
    }
}

#[derive(Args, Debug)]
#[command(allow_negative_numbers = true)]
pub struct PlanArgs {
    /// Map image (.bmp, .png) or point cloud (.las, .laz, .ply). Clouds may
    /// be several tiles: repeat --map, or give a folder or a quoted glob
    /// ("tiles/*.laz"); they form one scene in one local frame.
    #[arg(long, required = true)]
    pub map: Vec<PathBuf>,
    /// Start: x,y on a 2D map (pixels: x = column, y = row from the top);
    /// x,y,z in a cloud's own coordinates.
    #[arg(long, allow_hyphen_values = true)]
    pub start: String,
    /// Goal, as the start.
    #[arg(long, allow_hyphen_values = true)]
    pub goal: String,
    #[command(flatten)]
    pub opts: PlanOptions,
    #[command(flatten)]
    pub cloud_opts: CloudOptions,
    #[command(flatten)]
    pub output: OutputOptions,
    /// Export a path stage (.csv, .ply polyline, .las/.laz points) in the map's coordinates.
    #[arg(long)]
    pub export: Option<PathBuf>,
    /// Which stage --export writes: raw, downsampled, upsampled, smoothed (default: the last).
    #[arg(long)]
    pub export_stage: Option<String>,
    /// Record the cloud, the search trees and the path stages as MCAP here
    /// (for Foxglove), or with `--mcap-profile ros2` as this rosbag2 folder.
    #[arg(long)]
    pub mcap: Option<PathBuf>,
    /// The recording's profile: `foxglove` (one `.mcap` file of Foxglove's
    /// protobuf messages) or `ros2` (a rosbag2 folder of CDR messages, for
    /// `ros2 bag play`).
    #[arg(long, value_enum, default_value = "foxglove", requires = "mcap")]
    pub mcap_profile: McapProfile,
    /// Plan for a vehicle (clouds only): `quadrotor` adds its rotor-tip
    /// radius and tracking margin to the safe distance; `rover` plans on the
    /// drivable ground (start and goal on the terrain).
    #[arg(long, default_value = "none", value_parser = parse_vehicle)]
    pub vehicle: bto_core::vehicle::VehicleKind,
    /// With --vehicle: write the timed trajectory (`t,s,x,y,z,v,a`, file
    /// coordinates, every 0.1 s) of the smoothed path, under the vehicle's
    /// default limits, to this CSV file.
    #[arg(long)]
    pub trajectory_csv: Option<PathBuf>,
    /// COPC clouds without --region: read the corridor of every point
    /// within this many metres of the start-goal line (default: 3 % of the
    /// start-goal distance, at least 80 m). Without a path inside it, the
    /// margin is tripled and the plan retried once.
    #[arg(long)]
    pub corridor_margin: Option<f64>,
    #[command(flatten)]
    pub mission: MissionOptions,
}

fn parse_vehicle(s: &str) -> Result<bto_core::vehicle::VehicleKind, UnknownVehicle> {
    use bto_core::vehicle::VehicleKind;
    match s {
        "quadrotor" => Ok(VehicleKind::Quadrotor),
        "rover" => Ok(VehicleKind::Rover),
        "none" => Ok(VehicleKind::None),
        _ => Err(UnknownVehicle(s.to_string())),
    }
}

#[derive(Debug, thiserror::Error)]
#[error("unknown vehicle '{0}' (expected quadrotor, rover or none)")]
pub struct UnknownVehicle(String);

/// Where results go (plan and analyze).
#[derive(Args, Debug, Clone, Default)]
pub struct OutputOptions {
    /// Write the result as JSON to this file.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Draw a PNG: the 2D map, or a cloud's top view (height colours, solid
    /// columns tinted), with the trees and every path stage.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Hide the progress bar while loading a cloud.
    #[arg(long)]
    pub quiet: bool,
}

#[derive(Args, Debug, Clone)]
pub struct SpeedArgs {
    /// Scenario files (TOML), or folders of them (2D maps and scenarios
    /// without a vehicle are skipped).
    #[arg(required = true)]
    pub scenarios: Vec<PathBuf>,
    /// Runs in the kept app after the first (their median is reported).
    #[arg(long, default_value_t = 7)]
    pub runs: usize,
}

#[derive(Args, Debug)]
#[command(allow_negative_numbers = true)]
pub struct BenchArgs {
    /// Folder with map1.bmp … map8.bmp.
    #[arg(long, default_value = "assets/maps2d")]
    pub maps: PathBuf,
    /// Runs per map and planner.
    #[arg(long, default_value_t = 100)]
    pub runs: usize,
    /// Output folder for CSV, markdown, plots and the OMPL log.
    #[arg(long, default_value = "bench-out")]
    pub out: PathBuf,
    /// Only these maps (e.g. --only map1,map3).
    #[arg(long, value_delimiter = ',')]
    pub only: Vec<String>,
    /// Only these planners.
    #[arg(long, value_delimiter = ',')]
    pub planners: Vec<bto_core::PlannerKind>,
    /// First seed; run k uses seed + k.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Also run BTO-RRT's anytime mode (`plan --anytime`'s defaults) and
    /// report it next to the paper's first-join mode.
    #[arg(long)]
    pub anytime: bool,
    /// Hide the progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// Errors a command reports with exit code 2 (bad input) — one line on stderr.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    #[error("{0}")]
    BadInput(String),
    #[error("cannot write {path}: {reason}")]
    Output { path: String, reason: String },
    /// No path can exist (exit 1, like a search that found none).
    #[error("{0}")]
    NoPath(String),
}

impl From<crate::report::WriteError> for CliError {
    fn from(e: crate::report::WriteError) -> Self {
        CliError::Output { path: e.path, reason: e.reason }
    }
}

impl CliError {
    pub fn bad(msg: impl std::fmt::Display) -> Self {
        CliError::BadInput(msg.to_string())
    }
}

/// `--mcap-profile`.
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum McapProfile {
    #[default]
    Foxglove,
    Ros2,
}

impl From<McapProfile> for crate::report::recording::Profile {
    fn from(p: McapProfile) -> Self {
        match p {
            McapProfile::Foxglove => Self::Foxglove,
            McapProfile::Ros2 => Self::Ros2,
        }
    }
}
