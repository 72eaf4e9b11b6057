#!/usr/bin/env python3
"""A `--mcap-profile ros2` recording as ROS 2 users open it: the rosbag2
folder read with rosbags (pip: rosbags), every message deserialised twice,
with the definitions the bag carries and with ROS 2 Jazzy's own, so that a
definition of ours that differs from the standard one fails here.

    check_rosbag.py BAG_FOLDER [--again SAME_RUN_FOLDER] [--csv FLIGHT.csv] [--gnss] [--lidar]

Fails (exit 1) unless the bag has the profile's topics and types, the
metadata's counts are the file's, `/tf` follows the telemetry CSV (one
transform a step, the same times and displacements), header stamps are the
log times, the plan's paths are there, and with --again unless the same
run gave the same bytes.
"""
import argparse
import csv
import math
import sys
from collections import defaultdict
from pathlib import Path

from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

TYPES = {
    "/cloud": "sensor_msgs/msg/PointCloud2",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/vehicle/pose": "geometry_msgs/msg/PoseStamped",
    "/reference/pose": "geometry_msgs/msg/PoseStamped",
    "/plan/raw": "nav_msgs/msg/Path",
    "/plan/downsampled": "nav_msgs/msg/Path",
    "/plan/upsampled": "nav_msgs/msg/Path",
    "/plan/smoothed": "nav_msgs/msg/Path",
    "/plan/trees": "visualization_msgs/msg/MarkerArray",
    "/events": "rcl_interfaces/msg/Log",
}
OPTIONAL = {
    "/obstacles": "visualization_msgs/msg/MarkerArray",
    "/plan/replanned": "nav_msgs/msg/Path",
    "/gnss": "sensor_msgs/msg/NavSatFix",
    "/lidar": "sensor_msgs/msg/PointCloud2",
    "/sensed": "visualization_msgs/msg/MarkerArray",
}


def fail(msg):
    print(f"check_rosbag: {msg}", file=sys.stderr)
    sys.exit(1)


def stamp_ns(header_stamp):
    return header_stamp.sec * 1_000_000_000 + header_stamp.nanosec


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("bag")
    ap.add_argument("--again")
    ap.add_argument("--csv")
    ap.add_argument("--gnss", action="store_true")
    ap.add_argument("--lidar", action="store_true")
    a = ap.parse_args()
    bag = Path(a.bag)
    files = sorted(p.name for p in bag.iterdir())
    if set(files) != {"metadata.yaml", f"{bag.name}_0.mcap"}:
        fail(f"{bag}: expected metadata.yaml and {bag.name}_0.mcap, found {files}")
    if a.again:
        other = Path(a.again)
        for f in files:
            theirs = f.replace(bag.name, other.name)
            if (bag / f).read_bytes() != (other / theirs).read_bytes():
                fail(f"{bag / f} and {other / theirs}: the same run gave different bytes")

    jazzy = get_typestore(Stores.ROS2_JAZZY)
    counts = defaultdict(int)
    tf = []
    paths = {}
    events = []
    with AnyReader([bag]) as reader:
        topics = {c.topic: c for c in reader.connections}
        for topic, ty in TYPES.items():
            if topic not in topics:
                fail(f"no {topic} (has {sorted(topics)})")
        for topic, c in topics.items():
            want = TYPES.get(topic) or OPTIONAL.get(topic) or fail(f"unexpected topic {topic}")
            if c.msgtype != want:
                fail(f"{topic}: {c.msgtype}, expected {want}")
        if a.gnss and "/gnss" not in topics:
            fail("the cloud has a coordinate system but there is no /gnss")
        if a.lidar and not {"/lidar", "/sensed"} <= set(topics):
            fail("the vehicle has a LiDAR but there is no /lidar or /sensed")
        for c in reader.connections:
            if c.msgcount != sum(1 for _ in reader.messages(connections=[c])):
                fail(f"{c.topic}: metadata.yaml counts {c.msgcount} messages, the file holds another number")
        for c, t, raw in reader.messages():
            msg = reader.deserialize(raw, c.msgtype)
            # Jazzy's definition reads the same bytes back to the same bytes:
            # our layout is the standard one, field for field.
            standard = jazzy.deserialize_cdr(raw, c.msgtype)
            if bytes(jazzy.serialize_cdr(standard, c.msgtype)) != bytes(raw):
                fail(f"{c.topic}: the message is not a standard Jazzy {c.msgtype}")
            counts[c.topic] += 1
            header = getattr(msg, "header", None)
            if header is not None and stamp_ns(header.stamp) != t:
                fail(f"{c.topic}: header stamp {stamp_ns(header.stamp)} ns at log time {t} ns")
            if c.topic == "/tf":
                (tr,) = msg.transforms
                if (tr.header.frame_id, tr.child_frame_id) != ("map", "base_link"):
                    fail(f"/tf: {tr.header.frame_id} -> {tr.child_frame_id}")
                v = tr.transform.translation
                q = tr.transform.rotation
                if abs(math.sqrt(q.x**2 + q.y**2 + q.z**2 + q.w**2) - 1) > 1e-6:
                    fail("/tf: a rotation that is not a unit quaternion")
                tf.append((t, v.x, v.y, v.z))
            elif c.topic.startswith("/plan/") and c.msgtype == "nav_msgs/msg/Path":
                paths[c.topic] = [(p.pose.position.x, p.pose.position.y, p.pose.position.z) for p in msg.poses]
            elif c.topic == "/cloud":
                names = [f.name for f in msg.fields]
                if names[:3] != ["x", "y", "z"] or msg.width * msg.point_step != len(msg.data) or msg.width == 0:
                    fail(f"/cloud: fields {names}, {msg.width} points of {msg.point_step} bytes, {len(msg.data)} bytes")
            elif c.topic == "/events":
                events.append(msg.msg)
    if not any(e.startswith("verdict:") for e in events):
        fail(f"no verdict in /events: {events[-3:]}")
    smoothed = paths.get("/plan/smoothed") or fail("/plan/smoothed is empty")
    if len(smoothed) < 2:
        fail("/plan/smoothed has fewer than 2 points")
    rate = (len(tf) - 1) / max((tf[-1][0] - tf[0][0]) * 1e-9, 1e-9)
    if rate < 50:
        fail(f"/tf at {rate:.1f} Hz of simulated time")
    if a.csv:
        with open(a.csv) as f:
            rows = list(csv.DictReader(f))
        if len(rows) != len(tf):
            fail(f"{len(tf)} transforms on /tf, {len(rows)} telemetry rows")
        keys = list(rows[0])
        x, y, z = (next(k for k in keys if k.startswith(p)) for p in ("x_", "y_", "z_"))
        for (t, *p), r, (t0, *p0), r0 in zip(tf[1:], rows[1:], tf, rows):
            if abs(t * 1e-9 - float(r["t_s"])) > 6e-5:  # the CSV keeps 4 decimals
                fail(f"/tf at {t * 1e-9} s, telemetry at {r['t_s']} s")
            moved = [a1 - a0 for a1, a0 in zip(p, p0)]
            logged = [float(r[k]) - float(r0[k]) for k in (x, y, z)]
            if max(abs(u - v) for u, v in zip(moved, logged)) > 1e-3:
                fail(f"at {r['t_s']} s /tf moved {moved}, the telemetry {logged}")
    print(
        f"check_rosbag: {bag}: {sum(counts.values())} messages on {len(counts)} topics, "
        f"/tf {len(tf)} at {rate:.0f} Hz, /plan/smoothed {len(smoothed)} poses; "
        f"every message read with the bag's and Jazzy's definitions"
    )


if __name__ == "__main__":
    main()
