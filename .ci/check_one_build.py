#!/usr/bin/env python3
"""One build for run and test: every dependency unit `cargo build` compiles
is the very unit `cargo test --workspace` needs (same package, target,
features and profile), so the test run compiles no dependency again —
only our crates and their test targets, and the test-only dev-dependencies.
Dev-dependencies that turn on features of shared crates (divan's clap
`wrap_help` → terminal_size → rustix `termios` did, rebuilding ~35 crates
of Bevy's stack) break this.

Reads cargo's unit graph (`--unit-graph`, unstable: RUSTC_BOOTSTRAP=1 lets
the stable cargo print it; nothing is built).
"""
import json
import os
import subprocess
import sys

env = dict(os.environ, RUSTC_BOOTSTRAP="1")


def units(args):
    out = subprocess.run(
        ["cargo", *args, "--locked", "--unit-graph", "-Z", "unstable-options"],
        env=env, check=True, capture_output=True, text=True,
    ).stdout
    s = set()
    for u in json.loads(out)["units"]:
        if u["pkg_id"].startswith("path+"):
            continue  # our own crates are compiled for tests anyway
        p = u["profile"]
        s.add((u["pkg_id"].split("#")[-1], u["target"]["name"], u["mode"], tuple(u["features"]), p["opt_level"]))
    return s


build = units(["build"])
test = units(["test", "--workspace", "--no-run"])
twice = sorted(build - test)
if twice:
    print("check_one_build: cargo test would compile these dependencies again:", file=sys.stderr)
    for u in twice:
        print(f"  {u[0]} ({u[1]}, features {','.join(u[3]) or 'none'})", file=sys.stderr)
    sys.exit(1)
extra = sorted({u[0] for u in test - build})
print(f"check_one_build: {len(build)} dependency units, all reused by cargo test (test-only: {', '.join(extra)})")
