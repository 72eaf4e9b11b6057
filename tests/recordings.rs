//! MCAP recordings (`headless --mcap DIR`, `fly --mcap FILE`): written for
//! every run an app simulated, named as its telemetry is, the same bytes
//! for the same run at any `--jobs`. (`.ci/check_mcap.py` reads them with
//! the MCAP project's own Python reader and decodes every message.)

mod common;

use std::path::Path;

use common::{bin, root, tmp_dir};

const MAGIC: &[u8] = b"\x89MCAP0\r\n";

fn report(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn headless_records_each_run_with_the_same_bytes_at_any_jobs() {
    let scenarios = ["delft_street_level", "map1"].map(|s| root().join(format!("assets/scenarios/{s}.toml")));
    let mut recorded = Vec::new();
    for jobs in ["1", "2"] {
        let dir = tmp_dir(&format!("mcap-jobs{jobs}"));
        let rep = dir.join("report.json");
        let out = bin()
            .arg("headless")
            .args(&scenarios)
            .args(["--jobs", jobs, "--mcap"])
            .arg(&dir)
            .arg("--report")
            .arg(&rep)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
        let r = report(&rep);
        let s = &r["scenarios"];
        let file = s[0]["mcap"].as_str().expect("the flight was recorded");
        assert_eq!(Path::new(file), dir.join("delft_street_level.mcap"));
        // A 2D map is planned without an app: nothing to record.
        assert!(s[1].get("mcap").is_none(), "{}", s[1]);
        let bytes = std::fs::read(file).unwrap();
        assert!(bytes.starts_with(MAGIC) && bytes.ends_with(MAGIC), "an MCAP file, closed");
        recorded.push(bytes);
    }
    assert!(recorded[0] == recorded[1], "the same run gave different bytes with --jobs 2");
}

/// `bto-sim fly` of the shipped street-level mission, recorded to `mcap`.
fn fly(mcap: &Path) -> std::process::Output {
    bin()
        .arg("fly")
        .arg(root().join("assets/missions/delft_street_level.plan"))
        .arg("--cloud")
        .arg(root().join("assets/clouds/delft_ahn3_1.laz"))
        .args(["--crs", "EPSG:7415", "--mcap"])
        .arg(mcap)
        .output()
        .unwrap()
}

#[test]
fn fly_records_the_mission_flight_to_the_file_named() {
    let dir = tmp_dir("mcap-fly");
    let file = dir.join("flight.mcap");
    let out = fly(&file);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let bytes = std::fs::read(&file).unwrap();
    assert!(bytes.starts_with(MAGIC) && bytes.len() > 1_000_000, "{} bytes", bytes.len());
    // A folder in its place is refused before anything flies.
    let out = fly(&dir);
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
}

#[test]
fn plan_records_the_cloud_the_trees_and_the_stages_and_a_map_is_refused() {
    let dir = tmp_dir("mcap-plan");
    let plan = |file: &Path| {
        bin()
            .args(["plan", "--map"])
            .arg(root().join("assets/clouds/delft_ahn3_1.laz"))
            .args(["--start", "84960,447522,15", "--goal", "84872,447451,15", "--quiet", "--mcap"])
            .arg(file)
            .output()
            .unwrap()
    };
    let (a, b) = (dir.join("a.mcap"), dir.join("b.mcap"));
    for f in [&a, &b] {
        let out = plan(f);
        assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    }
    let bytes = std::fs::read(&a).unwrap();
    assert!(bytes.starts_with(MAGIC) && bytes.ends_with(MAGIC));
    assert!(bytes == std::fs::read(&b).unwrap(), "the same plan gave different bytes");
    for topic in ["/cloud", "/plan", "/events"] {
        assert!(bytes.windows(topic.len()).any(|w| w == topic.as_bytes()), "no {topic}");
    }
    let out = bin()
        .args(["plan", "--map"])
        .arg(root().join("assets/maps2d/map1.bmp"))
        .args(["--start", "10,10", "--goal", "100,100", "--mcap"])
        .arg(dir.join("map.mcap"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}

/// Every message of an MCAP file: topic, schema name and encoding, message
/// encoding, log time, bytes (read with the `mcap` crate).
struct Read {
    topic: String,
    schema: String,
    schema_encoding: String,
    encoding: String,
    log_time: u64,
    data: Vec<u8>,
}

fn read_mcap(path: &Path) -> Vec<Read> {
    let bytes = std::fs::read(path).unwrap();
    mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| {
            let m = m.unwrap();
            let schema = m.channel.schema.as_ref().expect("every channel has a schema");
            Read {
                topic: m.channel.topic.clone(),
                schema: schema.name.clone(),
                schema_encoding: schema.encoding.clone(),
                encoding: m.channel.message_encoding.clone(),
                log_time: m.log_time,
                data: m.data.to_vec(),
            }
        })
        .collect()
}

fn count(msgs: &[Read], topic: &str) -> usize {
    msgs.iter().filter(|m| m.topic == topic).count()
}

/// The telemetry CSV's rows: time and position columns.
fn csv_rows(path: &Path) -> Vec<[f64; 4]> {
    let text = std::fs::read_to_string(path).unwrap();
    text.lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').take(4).map(|x| x.parse().unwrap()).collect();
            [v[0], v[1], v[2], v[3]]
        })
        .collect()
}

/// `/tf` follows the telemetry: one transform per row, the same times (the
/// CSV keeps 4 decimals) and the same displacements (the scan is in metres).
fn assert_follows(tf: &[(u64, [f64; 3])], rows: &[[f64; 4]]) {
    assert_eq!(tf.len(), rows.len(), "one transform per telemetry row");
    for k in 1..tf.len() {
        assert!((tf[k].0 as f64 * 1e-9 - rows[k][0]).abs() < 6e-5, "time {k}");
        for i in 0..3 {
            let moved = tf[k].1[i] - tf[k - 1].1[i];
            let logged = rows[k][i + 1] - rows[k - 1][i + 1];
            assert!((moved - logged).abs() < 1e-3, "step {k}: /tf moved {moved}, the CSV {logged}");
        }
    }
}

fn length(points: &[[f64; 3]]) -> f64 {
    points
        .windows(2)
        .map(|w| ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2) + (w[1][2] - w[0][2]).powi(2)).sqrt())
        .sum()
}

/// The sensed-wall flight (a LiDAR, a replan, a coordinate system) run
/// headless into `dir` with `--mcap` (and `--csv`, `--report`) and `extra`.
fn sensed_wall(dir: &Path, extra: &[&str]) -> serde_json::Value {
    let rep = dir.join("report.json");
    let out = bin()
        .arg("headless")
        .arg(root().join("assets/scenarios/delft_unknown_wall_sensed.toml"))
        .arg("--mcap")
        .arg(dir)
        .arg("--csv")
        .arg(dir)
        .arg("--report")
        .arg(&rep)
        .args(extra)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    report(&rep)["scenarios"][0].clone()
}

/// The plan's smoothed stage in the report: its points and length.
fn smoothed(r: &serde_json::Value) -> (usize, f64) {
    let s = r["planning"]["stages"].as_array().unwrap().iter().find(|s| s["name"] == "smoothed").unwrap();
    (s["points"].as_u64().unwrap() as usize, s["length"].as_f64().unwrap())
}

#[test]
fn a_foxglove_recording_reads_back_with_its_schemas_tf_plan_and_scans() {
    use foxglove::Decode;
    let dir = tmp_dir("mcap-readback");
    let r = sensed_wall(&dir, &[]);
    let msgs = read_mcap(&dir.join("delft_unknown_wall_sensed.mcap"));
    let expected = [
        ("/cloud", "foxglove.PointCloud"),
        ("/plan", "foxglove.SceneUpdate"),
        ("/obstacles", "foxglove.SceneUpdate"),
        ("/tf", "foxglove.FrameTransforms"),
        ("/vehicle/pose", "foxglove.PoseInFrame"),
        ("/reference/pose", "foxglove.PoseInFrame"),
        ("/telemetry", "bto_sim.Telemetry"),
        ("/gnss", "foxglove.LocationFix"),
        ("/lidar", "foxglove.PointCloud"),
        ("/sensed", "foxglove.SceneUpdate"),
        ("/events", "foxglove.Log"),
    ];
    for (topic, schema) in expected {
        let m = msgs.iter().find(|m| m.topic == topic).unwrap_or_else(|| panic!("no {topic}"));
        assert_eq!(m.schema, schema, "{topic}");
        let enc = if topic == "/telemetry" { ("jsonschema", "json") } else { ("protobuf", "protobuf") };
        assert_eq!((m.schema_encoding.as_str(), m.encoding.as_str()), enc, "{topic}");
    }
    assert_eq!(msgs.iter().map(|m| m.topic.as_str()).collect::<std::collections::BTreeSet<_>>().len(), expected.len());
    assert_eq!(count(&msgs, "/cloud"), 1);
    // /tf every step, as the telemetry.
    let tf: Vec<(u64, [f64; 3])> = msgs
        .iter()
        .filter(|m| m.topic == "/tf")
        .map(|m| {
            let t = foxglove::messages::FrameTransforms::decode(&m.data[..]).unwrap();
            let v = t.transforms[0].translation.unwrap();
            (m.log_time, [v.x, v.y, v.z])
        })
        .collect();
    assert_follows(&tf, &csv_rows(&dir.join("delft_unknown_wall_sensed.csv")));
    assert_eq!(count(&msgs, "/telemetry"), tf.len());
    assert_eq!(count(&msgs, "/vehicle/pose"), tf.len());
    // The smoothed path has the plan's points.
    let plan = msgs.iter().find(|m| m.topic == "/plan").unwrap();
    let update = foxglove::messages::SceneUpdate::decode(&plan.data[..]).unwrap();
    let line = &update.entities.iter().find(|e| e.id == "smoothed").expect("a smoothed entity").lines[0];
    let points: Vec<[f64; 3]> = line.points.iter().map(|p| [p.x, p.y, p.z]).collect();
    let (n, len) = smoothed(&r);
    assert_eq!(points.len(), n);
    assert!((length(&points) - len).abs() < 1e-6 * len, "{} against {len}", length(&points));
    // One /lidar cloud per scan; the sensed map where it changed; the
    // verdict last.
    // Scans at a steady period (within a physics step), through the flight.
    let at: Vec<f64> = msgs.iter().filter(|m| m.topic == "/lidar").map(|m| m.log_time as f64 * 1e-9).collect();
    let period = (at[at.len() - 1] - at[0]) / (at.len() - 1) as f64;
    assert!(at.windows(2).all(|w| (w[1] - w[0] - period).abs() <= 1.01 / 240.0), "scans at a steady period");
    let sim = r["sim_time_s"].as_f64().unwrap();
    let scans = at.len() as f64;
    assert!(scans >= 10.0 && (scans - sim / period).abs() <= 1.5, "{scans} scans in {sim} s");
    assert!(count(&msgs, "/sensed") >= 1 && count(&msgs, "/sensed") as f64 <= scans);
    for m in msgs.iter().filter(|m| m.topic == "/lidar") {
        let c = foxglove::messages::PointCloud::decode(&m.data[..]).unwrap();
        assert!(c.point_stride == 12 && c.data.len() % 12 == 0 && c.data.len() / 12 <= 8192);
    }
    let last = msgs.iter().rev().find(|m| m.topic == "/events").unwrap();
    let log = foxglove::messages::Log::decode(&last.data[..]).unwrap();
    assert!(log.message.starts_with("verdict: PASS"), "{}", log.message);
}

/// `key: value` lines of the topic `name` in a rosbag2 `metadata.yaml`:
/// its message count.
fn yaml_count(yaml: &str, name: &str) -> Option<u64> {
    let at = yaml.find(&format!("name: \"{name}\"\n"))?;
    let rest = &yaml[at..];
    let line = rest.lines().find(|l| l.trim_start().starts_with("message_count:"))?;
    line.split(':').nth(1)?.trim().parse().ok()
}

#[test]
fn a_ros2_recording_is_a_rosbag2_folder_of_standard_messages_with_the_same_bytes_twice() {
    use bto_sim::report::recording::ros2_msgs::{Path as RosPath, PointCloud2, TfMessage};
    let cdr = |d: &[u8]| {
        assert_eq!(&d[..4], &[0, 1, 0, 0], "CDR, little-endian");
        d[4..].to_vec()
    };
    let mut bags = Vec::new();
    for k in 1..=2 {
        let dir = tmp_dir(&format!("ros2-{k}"));
        let r = sensed_wall(&dir, &["--mcap-profile", "ros2"]);
        let bag = dir.join("delft_unknown_wall_sensed");
        assert_eq!(r["mcap"].as_str().map(Path::new), Some(bag.as_path()));
        let mut files: Vec<String> =
            std::fs::read_dir(&bag).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        files.sort();
        assert_eq!(files, ["delft_unknown_wall_sensed_0.mcap", "metadata.yaml"]);
        bags.push((dir, r));
    }
    let (dir, r) = &bags[0];
    let bag = dir.join("delft_unknown_wall_sensed");
    for f in ["delft_unknown_wall_sensed_0.mcap", "metadata.yaml"] {
        let (a, b) = (
            std::fs::read(bag.join(f)).unwrap(),
            std::fs::read(bags[1].0.join("delft_unknown_wall_sensed").join(f)).unwrap(),
        );
        assert!(a == b, "{f}: the same run gave different bytes");
    }
    let msgs = read_mcap(&bag.join("delft_unknown_wall_sensed_0.mcap"));
    let yaml = std::fs::read_to_string(bag.join("metadata.yaml")).unwrap();
    assert!(yaml.starts_with("rosbag2_bagfile_information:\n  version: 8\n  storage_identifier: mcap\n"));
    let expected = [
        ("/cloud", "sensor_msgs/msg/PointCloud2"),
        ("/tf", "tf2_msgs/msg/TFMessage"),
        ("/vehicle/pose", "geometry_msgs/msg/PoseStamped"),
        ("/reference/pose", "geometry_msgs/msg/PoseStamped"),
        ("/plan/raw", "nav_msgs/msg/Path"),
        ("/plan/downsampled", "nav_msgs/msg/Path"),
        ("/plan/upsampled", "nav_msgs/msg/Path"),
        ("/plan/smoothed", "nav_msgs/msg/Path"),
        ("/plan/replanned", "nav_msgs/msg/Path"),
        ("/plan/trees", "visualization_msgs/msg/MarkerArray"),
        ("/obstacles", "visualization_msgs/msg/MarkerArray"),
        ("/lidar", "sensor_msgs/msg/PointCloud2"),
        ("/sensed", "visualization_msgs/msg/MarkerArray"),
        ("/gnss", "sensor_msgs/msg/NavSatFix"),
        ("/events", "rcl_interfaces/msg/Log"),
    ];
    for (topic, ty) in expected {
        let m = msgs.iter().find(|m| m.topic == topic).unwrap_or_else(|| panic!("no {topic}"));
        assert_eq!((m.schema.as_str(), m.schema_encoding.as_str(), m.encoding.as_str()), (ty, "ros2msg", "cdr"));
        assert_eq!(yaml_count(&yaml, topic), Some(count(&msgs, topic) as u64), "{topic} in metadata.yaml");
    }
    let tf: Vec<(u64, [f64; 3])> = msgs
        .iter()
        .filter(|m| m.topic == "/tf")
        .map(|m| {
            let (t, _) = cdr_encoding::from_bytes::<TfMessage, byteorder::LittleEndian>(&cdr(&m.data)).unwrap();
            let s = &t.transforms[0];
            assert_eq!((s.header.frame_id.as_str(), s.child_frame_id.as_str()), ("map", "base_link"));
            let stamp = s.header.stamp.sec as u64 * 1_000_000_000 + s.header.stamp.nanosec as u64;
            assert_eq!(stamp, m.log_time, "header stamps are the log times");
            (m.log_time, [s.transform.0.x, s.transform.0.y, s.transform.0.z])
        })
        .collect();
    assert_follows(&tf, &csv_rows(&dir.join("delft_unknown_wall_sensed.csv")));
    let path = msgs.iter().find(|m| m.topic == "/plan/smoothed").unwrap();
    let (p, _) = cdr_encoding::from_bytes::<RosPath, byteorder::LittleEndian>(&cdr(&path.data)).unwrap();
    let points: Vec<[f64; 3]> =
        p.poses.iter().map(|q| [q.pose.position.x, q.pose.position.y, q.pose.position.z]).collect();
    let (n, len) = smoothed(r);
    assert_eq!(points.len(), n);
    assert!((length(&points) - len).abs() < 1e-6 * len);
    let cloud = msgs.iter().find(|m| m.topic == "/cloud").unwrap();
    let (c, _) = cdr_encoding::from_bytes::<PointCloud2, byteorder::LittleEndian>(&cdr(&cloud.data)).unwrap();
    assert_eq!((c.height, c.data.len()), (1, (c.width * c.point_step) as usize));
    assert_eq!(c.fields.iter().map(|f| f.name.as_str()).collect::<Vec<_>>()[..3], ["x", "y", "z"]);
}

#[test]
fn bad_recording_arguments_fail_before_running_and_leave_nothing_behind() {
    let dir = tmp_dir("mcap-bad");
    let scenario = root().join("assets/scenarios/delft_street_level.toml");
    let run = |args: &[&std::ffi::OsStr]| bin().arg("headless").arg(&scenario).args(args).output().unwrap();
    // An unknown profile, and a profile without --mcap.
    let out = run(&["--mcap".as_ref(), dir.as_os_str(), "--mcap-profile".as_ref(), "rosbag".as_ref()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("invalid value 'rosbag'"));
    let out = run(&["--mcap-profile".as_ref(), "ros2".as_ref()]);
    assert_eq!(out.status.code(), Some(2));
    // A folder that cannot be made (under a file).
    let file = dir.join("a-file");
    std::fs::write(&file, "x").unwrap();
    let out = run(&["--mcap".as_ref(), file.join("sub").as_os_str(), "--mcap-profile".as_ref(), "ros2".as_ref()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
    // fly into a folder that is not a bag: refused, left as it was.
    let not_bag = dir.join("photos");
    std::fs::create_dir_all(&not_bag).unwrap();
    std::fs::write(not_bag.join("a.jpg"), "x").unwrap();
    let out = bin()
        .arg("fly")
        .arg(root().join("assets/missions/delft_street_level.plan"))
        .arg("--cloud")
        .arg(root().join("assets/clouds/delft_ahn3_1.laz"))
        .args(["--mcap-profile", "ros2", "--mcap"])
        .arg(&not_bag)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("not a rosbag2 folder"));
    let left: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(left.len(), 2, "{left:?}");
    assert_eq!(std::fs::read_dir(&not_bag).unwrap().count(), 1);
}

#[test]
fn the_window_records_each_run_it_simulates_when_it_ends() {
    use bto_sim::app::record::{RecordPlugin, RecordTarget};
    use bto_sim::app::sim::verdict::Verdict;
    use bto_sim::mission::scenario::Scenario;
    use bto_sim::report::recording::Profile;
    let dir = tmp_dir("gui-record");
    let scenario = Scenario::load(&root().join("assets/scenarios/delft_street_level.toml")).unwrap();
    // The window's plugins without the window: the same record system.
    let mut app =
        bto_sim::app::build_app(scenario, &common::assets(), bto_sim::app::AppMode::Headless { steps_per_update: 240 });
    app.add_plugins(RecordPlugin { path: dir.join("flight.mcap"), profile: Profile::Foxglove });
    common::tick_until(&mut app, 20_000, |w| w.resource::<Verdict>().0.is_some());
    app.update();
    assert_eq!(app.world().resource::<RecordTarget>().written, 1);
    let msgs = read_mcap(&dir.join("flight.mcap"));
    let steps = app.world().resource::<bto_sim::app::sim::vehicle::Flight>().telemetry.len();
    assert!(steps > 1000 && count(&msgs, "/tf") == steps, "{} transforms, {steps} steps", count(&msgs, "/tf"));
    // The next run goes beside it.
    app.world_mut().write_message(bto_sim::app::sim::vehicle::SimulateRequest);
    common::tick_until(&mut app, 20_000, |w| w.resource::<RecordTarget>().written == 2);
    assert!(dir.join("flight-2.mcap").is_file());
}

#[test]
fn a_campaign_keeps_the_recording_of_its_worst_run_only_at_any_jobs() {
    let scenario = root().join("assets/scenarios/delft_street_level_wind.toml");
    let mut kept = Vec::new();
    for jobs in ["1", "2"] {
        let dir = tmp_dir(&format!("mcap-campaign-{jobs}"));
        let rep = dir.join("report.json");
        let out = bin()
            .arg("headless")
            .arg(&scenario)
            .args(["--jobs", jobs, "--mcap"])
            .arg(dir.join("rec"))
            .arg("--report")
            .arg(&rep)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
        let runs = report(&rep)["scenarios"][0]["runs"].as_array().unwrap().clone();
        assert_eq!(runs.len(), 10);
        let worst = runs
            .iter()
            .min_by(|a, b| a["min_clearance_m"].as_f64().unwrap().total_cmp(&b["min_clearance_m"].as_f64().unwrap()))
            .unwrap();
        // Every run passes: the worst one's recording, and nothing else.
        let named: Vec<&str> = runs.iter().filter_map(|r| r["mcap"].as_str()).collect();
        assert_eq!(named, [worst["mcap"].as_str().unwrap()]);
        let files: Vec<_> = std::fs::read_dir(dir.join("rec")).unwrap().map(|e| e.unwrap().path()).collect();
        assert_eq!(files, [Path::new(named[0]).to_path_buf()]);
        kept.push(std::fs::read(&files[0]).unwrap());
    }
    assert!(kept[0] == kept[1], "--jobs 2 recorded another worst run");
}

/// A minimal Foxglove WebSocket client (RFC 6455 framing by hand: the
/// handshake, unmasked server frames, masked client frames).
mod ws {
    use std::io::{BufRead, BufReader, Read, Write};
    use std::net::TcpStream;

    pub struct Client {
        reader: BufReader<TcpStream>,
        stream: TcpStream,
    }

    pub enum Frame {
        Text(String),
        Binary(Vec<u8>),
        Closed,
    }

    impl Client {
        pub fn connect(port: u16) -> Option<Self> {
            let mut stream = TcpStream::connect(("127.0.0.1", port)).ok()?;
            let request = format!(
                "GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n\
                 Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\
                 Sec-WebSocket-Protocol: foxglove.sdk.v1\r\n\r\n"
            );
            stream.write_all(request.as_bytes()).ok()?;
            let mut reader = BufReader::new(stream.try_clone().ok()?);
            let mut status = String::new();
            reader.read_line(&mut status).ok()?;
            assert!(status.contains(" 101 "), "handshake: {status}");
            loop {
                let mut line = String::new();
                reader.read_line(&mut line).ok()?;
                if line == "\r\n" {
                    break;
                }
            }
            Some(Self { reader, stream })
        }

        pub fn read(&mut self) -> Frame {
            let mut h = [0u8; 2];
            if self.reader.read_exact(&mut h).is_err() {
                return Frame::Closed;
            }
            let mut len = (h[1] & 0x7f) as u64;
            if len == 126 {
                let mut b = [0u8; 2];
                self.reader.read_exact(&mut b).unwrap();
                len = u16::from_be_bytes(b) as u64;
            } else if len == 127 {
                let mut b = [0u8; 8];
                self.reader.read_exact(&mut b).unwrap();
                len = u64::from_be_bytes(b);
            }
            let mut payload = vec![0u8; len as usize];
            if self.reader.read_exact(&mut payload).is_err() {
                return Frame::Closed;
            }
            match h[0] & 0x0f {
                1 => Frame::Text(String::from_utf8(payload).unwrap()),
                2 => Frame::Binary(payload),
                8 => Frame::Closed,
                _ => self.read(),
            }
        }

        pub fn send_text(&mut self, text: &str) {
            let mask = [0x12u8, 0x34, 0x56, 0x78];
            let b = text.as_bytes();
            let mut frame = vec![0x81];
            if b.len() < 126 {
                frame.push(0x80 | b.len() as u8);
            } else {
                frame.push(0x80 | 126);
                frame.extend_from_slice(&(b.len() as u16).to_be_bytes());
            }
            frame.extend_from_slice(&mask);
            frame.extend(b.iter().enumerate().map(|(i, x)| x ^ mask[i % 4]));
            self.stream.write_all(&frame).unwrap();
        }
    }
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

#[test]
fn the_live_view_serves_a_headless_run_to_a_client_that_connects_late() {
    let port = free_port();
    let run = bin()
        .arg("headless")
        .arg(root().join("assets/scenarios/delft_street_level.toml"))
        .args(["--foxglove", &format!("127.0.0.1:{port}"), "--foxglove-speed", "10"])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Connect late: the plan (and its scene) went out before.
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let mut client = None;
    for _ in 0..400 {
        if let Some(c) = ws::Client::connect(port) {
            client = Some(c);
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(25));
    }
    let mut client = client.expect("the live view serves");
    let mut topics = std::collections::BTreeMap::new();
    let mut subscribed = false;
    let mut got: std::collections::BTreeMap<String, Vec<u64>> = Default::default();
    let mut verdict = false;
    let mut clock = Vec::new();
    loop {
        match client.read() {
            ws::Frame::Text(t) => {
                let v: serde_json::Value = serde_json::from_str(&t).unwrap();
                if v["op"] == "advertise" {
                    for c in v["channels"].as_array().unwrap() {
                        topics.insert(c["id"].as_u64().unwrap(), c["topic"].as_str().unwrap().to_string());
                    }
                }
                if !subscribed && ["/cloud", "/plan", "/tf", "/events"].iter().all(|t| topics.values().any(|x| x == t))
                {
                    let subs: Vec<String> =
                        topics.keys().map(|id| format!("{{\"id\":{id},\"channelId\":{id}}}")).collect();
                    client.send_text(&format!("{{\"op\":\"subscribe\",\"subscriptions\":[{}]}}", subs.join(",")));
                    subscribed = true;
                }
            }
            ws::Frame::Binary(b) if b[0] == 1 => {
                let sub = u32::from_le_bytes(b[1..5].try_into().unwrap()) as u64;
                let t = u64::from_le_bytes(b[5..13].try_into().unwrap());
                let topic = topics[&sub].clone();
                verdict |= topic == "/events" && b.windows(9).any(|w| w == b"verdict: ");
                got.entry(topic).or_default().push(t);
            }
            ws::Frame::Binary(b) if b[0] == 2 => clock.push(u64::from_le_bytes(b[1..9].try_into().unwrap())),
            ws::Frame::Binary(_) => {}
            ws::Frame::Closed => break,
        }
    }
    let out = run.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    // The simulated clock came too (the server must advertise its time
    // capability for that), rising.
    assert!(clock.len() > 10 && clock.windows(2).all(|w| w[0] <= w[1]), "{} clock messages", clock.len());
    // The scene came again for this client, which subscribed after the plan.
    assert!(got.get("/cloud").is_some_and(|v| !v.is_empty()), "no /cloud: {:?}", got.keys());
    assert!(got.contains_key("/plan"));
    let tf = &got["/tf"];
    let span = (tf[tf.len() - 1] - tf[0]) as f64 * 1e-9;
    assert!(span > 1.0 && (tf.len() - 1) as f64 / span >= 50.0, "{} transforms over {span} s", tf.len());
    assert!(tf.windows(2).all(|w| w[0] <= w[1]));
    assert!(verdict, "no verdict on /events");
}

#[test]
fn a_taken_port_is_a_one_line_error_before_anything_runs() {
    let held = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let port = held.local_addr().unwrap().port();
    let out = bin()
        .arg("headless")
        .arg(root().join("assets/scenarios/map1.toml"))
        .args(["--foxglove", &format!("127.0.0.1:{port}")])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains(&format!("--foxglove 127.0.0.1:{port}: cannot serve")), "{err}");
}
