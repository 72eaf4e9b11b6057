#!/usr/bin/env python3
"""The scale-out files as CI runs them: the GitHub workflow against the
GitHub workflow schema, the Kubernetes Job against the Kubernetes schema
(both offline, with check-jsonschema and kubernetes-validate), and every
workflow job that calls bto-sim gets the binary first (builds it or
downloads the build job's artifact)."""
import subprocess
import sys

from ruamel.yaml import YAML

WORKFLOW = ".github/workflows/campaign.yml"
JOB = "deploy/k8s/campaign-job.yaml"

subprocess.run(["check-jsonschema", "--builtin-schema", "vendor.github-workflows", WORKFLOW], check=True)
subprocess.run(["kubernetes-validate", JOB], check=True)

wf = YAML(typ="safe").load(open(WORKFLOW))
bad = []
for name, job in wf["jobs"].items():
    runs = [s.get("run", "") for s in job.get("steps", [])]
    calls = [i for i, r in enumerate(runs) if "bto-sim " in r and "cargo build" not in r]
    if not calls:
        continue
    first = calls[0]
    gets = [
        i
        for i, s in enumerate(job["steps"])
        if ("cargo build" in s.get("run", "") and "bto-sim" in s.get("run", ""))
        or (s.get("uses", "").startswith("actions/download-artifact") and s.get("with", {}).get("name") == "bto-sim")
    ]
    if not gets or gets[0] > first:
        bad.append(name)
if bad:
    sys.exit(f"{WORKFLOW}: jobs {bad} call bto-sim without building or downloading it first")
print(f"check_deploy: {WORKFLOW} and {JOB} valid; every job that calls bto-sim has it")
