#!/usr/bin/env python3
"""A recording as Foxglove users open it: read with the MCAP project's own
reader (pip: mcap, mcap-protobuf-support), every protobuf message decoded
with the schema the file carries.

    check_mcap.py FLIGHT.mcap [--again SAME_RUN.mcap] [--csv FLIGHT.csv] [--gnss] [--lidar]

Fails (exit 1) unless the file has the Foxglove profile's topics with
Foxglove's schemas, `/tf` at 50 Hz of simulated time or more, log times
from 0 in simulated time, a metadata record naming the frame's origin,
units and CRS, `/telemetry` with the CSV's columns, and a verdict in
`/events`; with --again, unless the same run gave the same bytes.
"""
import argparse
import json
import sys
from collections import defaultdict

from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

FOXGLOVE = {
    "/cloud": "foxglove.PointCloud",
    "/plan": "foxglove.SceneUpdate",
    "/tf": "foxglove.FrameTransforms",
    "/vehicle/pose": "foxglove.PoseInFrame",
    "/reference/pose": "foxglove.PoseInFrame",
    "/events": "foxglove.Log",
}


def fail(msg):
    print(f"check_mcap: {msg}", file=sys.stderr)
    sys.exit(1)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("mcap")
    ap.add_argument("--again")
    ap.add_argument("--csv")
    ap.add_argument("--gnss", action="store_true", help="the cloud has a CRS: /gnss must be there")
    ap.add_argument("--lidar", action="store_true", help="the vehicle has a LiDAR: /lidar and /sensed must be there")
    a = ap.parse_args()

    if a.again and open(a.mcap, "rb").read() != open(a.again, "rb").read():
        fail(f"{a.mcap} and {a.again}: the same run gave different bytes")

    with open(a.mcap, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        topics = {c.topic: c for c in summary.channels.values()}
        schemas = summary.schemas
        for topic, name in FOXGLOVE.items():
            if topic not in topics:
                fail(f"no {topic} channel (has {sorted(topics)})")
            s = schemas[topics[topic].schema_id]
            if s.name != name or s.encoding != "protobuf" or topics[topic].message_encoding != "protobuf":
                fail(f"{topic}: schema {s.name} ({s.encoding}, {topics[topic].message_encoding}), expected {name}")
        if "/obstacles" in topics and schemas[topics["/obstacles"].schema_id].name != "foxglove.SceneUpdate":
            fail("/obstacles is not a foxglove.SceneUpdate")
        tel = topics.get("/telemetry") or fail("no /telemetry channel")
        if tel.message_encoding != "json" or schemas[tel.schema_id].encoding != "jsonschema":
            fail("/telemetry is not JSON with a JSON schema")
        if a.lidar:
            for topic, name in (("/lidar", "foxglove.PointCloud"), ("/sensed", "foxglove.SceneUpdate")):
                if topic not in topics or schemas[topics[topic].schema_id].name != name:
                    fail(f"the vehicle has a LiDAR but there is no {topic} ({name})")
        if a.gnss and "/gnss" not in topics:
            fail("the cloud has a coordinate system but there is no /gnss")
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        if "bto_sim" not in meta or not {"origin", "units", "crs", "frame"} <= set(meta["bto_sim"]):
            fail(f"no bto_sim metadata with origin, units, crs and frame: {meta}")

        times = defaultdict(list)
        counts = defaultdict(int)
        verdict = None
        telemetry_keys = None
        protobuf = [t for t, c in topics.items() if c.message_encoding == "protobuf"]
        for message in (m for _, _, m in reader.iter_messages(topics=["/telemetry"])):
            counts["/telemetry"] += 1
            times["/telemetry"].append(message.log_time)
            row = json.loads(message.data)
            telemetry_keys = list(row.keys())
            if not all(v is None or isinstance(v, (int, float)) for v in row.values()):
                fail(f"/telemetry: not numbers: {row}")
        for schema, channel, message, decoded in reader.iter_decoded_messages(topics=protobuf):
            t = channel.topic
            counts[t] += 1
            times[t].append(message.log_time)
            if t == "/cloud":
                names = [fl.name for fl in decoded.fields]
                if names[:3] != ["x", "y", "z"] or decoded.frame_id != "map" or decoded.point_stride < 12:
                    fail(f"/cloud: fields {names}, frame {decoded.frame_id}, stride {decoded.point_stride}")
                if len(decoded.data) == 0 or len(decoded.data) % decoded.point_stride:
                    fail(f"/cloud: {len(decoded.data)} bytes of points at stride {decoded.point_stride}")
            elif t == "/tf":
                tr = decoded.transforms[0]
                if (tr.parent_frame_id, tr.child_frame_id) != ("map", "base_link"):
                    fail(f"/tf: {tr.parent_frame_id} → {tr.child_frame_id}")
                q = tr.rotation
                if abs(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w - 1) > 1e-6:
                    fail(f"/tf: attitude {q} is not a unit quaternion")
            elif t == "/lidar":
                if decoded.frame_id != "map" or decoded.point_stride != 12 or len(decoded.data) % 12:
                    fail(f"/lidar: frame {decoded.frame_id}, stride {decoded.point_stride}, {len(decoded.data)} bytes")
            elif t == "/plan" and message.log_time == 0:
                ids = {e.id for e in decoded.entities}
                if not {"smoothed", "start_tree"} <= ids:
                    fail(f"/plan: entities {sorted(ids)}")
            elif t == "/events" and decoded.message.startswith("verdict: "):
                verdict = decoded.message
    for t, ts in times.items():
        if ts != sorted(ts):
            fail(f"{t}: log times go back")
    if times["/cloud"] != [0]:
        fail(f"/cloud: log times {times['/cloud'][:3]}, expected one message at 0")
    tf = times["/tf"]
    duration = (tf[-1] - tf[0]) / 1e9 if tf else 0
    if duration <= 0 or len(tf) - 1 < 50 * duration:
        fail(f"/tf: {len(tf)} messages over {duration:.2f} s of simulated time, under 50 Hz")
    if counts["/vehicle/pose"] != len(tf) or counts["/telemetry"] != len(tf):
        fail(f"poses {counts['/vehicle/pose']}, telemetry {counts['/telemetry']}, /tf {len(tf)}")
    if verdict is None:
        fail("no verdict in /events")
    if a.csv:
        header = open(a.csv).readline().strip().split(",")
        if telemetry_keys != header:
            fail(f"/telemetry keys {telemetry_keys} differ from the CSV's columns {header}")
    print(
        f"check_mcap: {a.mcap}: {sum(counts.values())} messages on {len(counts)} topics, "
        f"/tf {len(tf)} over {duration:.1f} s; {verdict}"
    )


if __name__ == "__main__":
    main()
