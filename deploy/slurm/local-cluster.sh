#!/bin/bash
# A one-node Slurm cluster on localhost runs a campaign as a job array of 4
# shards, merges the shards' reports and checks that the merged report
# equals a single-process run of the same campaign (wall times aside).
#   deploy/slurm/local-cluster.sh [SCENARIOS]   (default: the street wind campaign)
# Needs root (it starts munged, slurmctld and slurmd) and installs
# slurm-wlm and munge from Debian's packages when missing. Run from the
# repository root after `cargo build`.
set -euo pipefail
scenarios=$(realpath "${1:-assets/scenarios/delft_street_level_wind.toml}")
export BTO_SIM=${BTO_SIM:-$PWD/target/debug/bto-sim}
test -x "$BTO_SIM" || { echo "build bto-sim first (cargo build)"; exit 2; }
if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq && apt-get install -y -qq slurm-wlm munge >/dev/null
fi
work=$(mktemp -d)
host=$(hostname -s)
# munge: a key and the daemon.
mkdir -p /etc/munge /run/munge /var/lib/munge /var/log/munge
[ -s /etc/munge/munge.key ] || dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
chown -R munge: /etc/munge /run/munge /var/lib/munge /var/log/munge 2>/dev/null || true
chmod 400 /etc/munge/munge.key
pgrep -x munged >/dev/null || munged --force
mkdir -p "$work/state" "$work/spool" "$work/out"
cat >"$work/slurm.conf" <<CONF
ClusterName=local
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
MpiDefault=none
JobCompType=jobcomp/none
AccountingStorageType=accounting_storage/none
NodeName=$host CPUs=$(nproc) State=UNKNOWN
PartitionName=local Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF=$work/slurm.conf
slurmctld -D -f "$SLURM_CONF" &
ctld=$!
slurmd -D -f "$SLURM_CONF" &
d=$!
trap 'kill $ctld $d 2>/dev/null || true' EXIT
for _ in $(seq 60); do
    sinfo -h -o %T 2>/dev/null | grep -qE "idle|mix" && break
    sleep 1
done
sinfo
echo "local-cluster: submitting 4 shards of $scenarios"
(cd "$work/out" && sbatch --wait --array=0-3 --chdir="$PWD" --export=ALL "$OLDPWD/deploy/slurm/campaign.sbatch" \
    "$scenarios" "$work/out")
"$BTO_SIM" report merge "$work"/out/shard-*.json --out "$work/merged.json" >/dev/null || test $? -eq 1
"$BTO_SIM" headless "$scenarios" --jobs 2 --report "$work/single.json" >/dev/null 2>&1 || test $? -eq 1
python3 - "$work/merged.json" "$work/single.json" <<'PY'
import json, sys
SKIP = ("wall_time_s", "real_time_factor", "telemetry_csv", "time_ms")
worst = [0.0, ""]
bad = []
def cmp(a, b, path=""):
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if k not in SKIP:
                cmp(a.get(k), b.get(k), f"{path}.{k}")
    elif isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        for i, (x, y) in enumerate(zip(a, b)):
            cmp(x, y, f"{path}[{i}]")
    elif isinstance(a, float) and isinstance(b, float):
        rel = abs(a - b) / max(abs(a), abs(b), 1e-300)
        if rel > worst[0]:
            worst[:] = [rel, path]
        if rel > 1e-9:
            bad.append(f"{path}: {a!r} != {b!r}")
    elif a != b:
        bad.append(f"{path}: {a!r} != {b!r}")
m, s = (json.load(open(p)) for p in sys.argv[1:])
cmp(m, s)
if bad:
    print("\n".join(bad[:20]))
    sys.exit("local-cluster: the merged shards differ from the single-process run")
runs = sum(len(e.get("runs", [])) or 1 for e in m["scenarios"])
exact = "bit for bit" if worst[0] == 0.0 else f"every verdict and count equal, numbers within {worst[0]:.1e} (relative, at {worst[1]})"
print(f"local-cluster: 4 Slurm array tasks, {runs} runs merged: equal to the single-process run, {exact}")
PY
