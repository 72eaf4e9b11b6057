#!/usr/bin/env python3
"""The live view as Foxglove connects to it: `bto-sim headless SCENARIO
--foxglove HOST:PORT` started, a WebSocket client (pip: websockets) on the
Foxglove protocol (subprotocol foxglove.sdk.v1) subscribed to every
channel, messages counted until the run ends.

    check_live.py BTO_SIM SCENARIO [--port 8765] [--speed 20]

Fails (exit 1) unless the server advertises the profile's topics, the
client (which connects after the plan went out) still gets the cloud and
the plan, /tf comes at 50 Hz of simulated time or more with rising log
times, /telemetry is JSON, the verdict comes on /events, and the run exits
0. A second client that connects and vanishes must not stop the run.
"""
import argparse
import asyncio
import json
import struct
import subprocess
import sys

import websockets

TOPICS = {"/cloud", "/plan", "/tf", "/vehicle/pose", "/reference/pose", "/telemetry", "/events"}


def fail(msg):
    print(f"check_live: {msg}", file=sys.stderr)
    sys.exit(1)


async def connect(url):
    for _ in range(300):
        try:
            return await websockets.connect(url, subprotocols=["foxglove.sdk.v1"], max_size=None)
        except OSError:
            await asyncio.sleep(0.05)
    fail(f"no server at {url}")


async def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("binary")
    ap.add_argument("scenario")
    ap.add_argument("--port", type=int, default=8765)
    ap.add_argument("--speed", type=float, default=20)
    a = ap.parse_args()
    url = f"ws://127.0.0.1:{a.port}"
    run = subprocess.Popen(
        [a.binary, "headless", a.scenario, "--foxglove", f"127.0.0.1:{a.port}", "--foxglove-speed", str(a.speed)],
        stderr=subprocess.PIPE,
        text=True,
    )
    # A client that connects and vanishes at once.
    ghost = await connect(url)
    await ghost.close()
    ws = await connect(url)
    channels = {}
    subscribed = False
    counts = {}
    times = {}
    verdict = None
    keys = None
    try:
        while True:
            try:
                frame = await asyncio.wait_for(ws.recv(), timeout=1.0)
            except asyncio.TimeoutError:
                if run.poll() is not None:
                    break
                continue
            except websockets.ConnectionClosed:
                break
            if isinstance(frame, str):
                msg = json.loads(frame)
                if msg.get("op") == "advertise":
                    for c in msg["channels"]:
                        channels[c["id"]] = c["topic"]
                    # Subscribe once every topic of the profile is there.
                    if not subscribed and TOPICS <= set(channels.values()):
                        subs = [{"id": cid, "channelId": cid} for cid in channels]
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                        subscribed = True
                continue
            if frame[0] != 0x01:  # only message data
                continue
            sub, log_time = struct.unpack_from("<IQ", frame, 1)
            payload = frame[13:]
            topic = channels.get(sub, "?")
            counts[topic] = counts.get(topic, 0) + 1
            times.setdefault(topic, []).append(log_time)
            if topic == "/telemetry":
                keys = list(json.loads(payload))
            elif topic == "/events" and b"verdict: " in payload:
                text = payload[payload.index(b"verdict: "):]
                verdict = bytes(b for b in text.split(b"\x22")[0] if b >= 0x20).decode(errors="replace")
    finally:
        await ws.close()
    code = run.wait(timeout=60)
    err = run.stderr.read()
    if code != 0:
        fail(f"the run exited {code}: {err[-400:]}")
    if not subscribed:
        fail(f"the profile's topics were never advertised: {sorted(set(channels.values()))}")
    for t in ("/cloud", "/plan"):
        if counts.get(t, 0) < 1:
            fail(f"a client that connected after the plan got no {t}")
    tf = times.get("/tf", [])
    span = (tf[-1] - tf[0]) / 1e9 if len(tf) > 1 else 0
    if span <= 0 or (len(tf) - 1) / span < 50:
        fail(f"/tf: {len(tf)} messages over {span:.2f} s of simulated time")
    if tf != sorted(tf):
        fail("/tf: log times go back")
    if not keys or keys[0] != "t_s":
        fail(f"/telemetry: keys {keys}")
    if verdict is None:
        fail("no verdict on /events")
    print(f"check_live: {sum(counts.values())} messages on {len(counts)} topics, /tf {len(tf)} over {span:.1f} s; {verdict}")


asyncio.run(main())
