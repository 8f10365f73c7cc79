#!/usr/bin/env bash
# scripts/slurm-sweep on a real Slurm (the cluster it reaches, or its own single-node one): the
# seed's paper.yaml in 3 array tasks, merged, equals the sweep run in one go (timings aside).
set -u
src=$(cd "$(dirname "$0")/.." && pwd)
bin=$src/build/apps/elbowcal
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
job=$("$src/scripts/slurm-sweep" "$src/scenarios/paper.yaml" --shards 3 --out "$dir/slurm" 2> "$dir/slurm.err")
status=$?
if [ $status -ne 0 ]; then
  cat "$dir/slurm.err"
  echo "FAIL slurm-sweep exited with $status"
  exit 1
fi
"$bin" sweep "$src/scenarios/paper.yaml" --out "$dir/plain" --quiet > /dev/null
/usr/bin/python3 - "$dir/slurm" "$dir/plain" "$job" <<'PY'
import csv, json, sys
slurm, plain, job = sys.argv[1:4]
timing = {"solve_ms", "total_ms", "online_us_per_sample"}
def rows(d):
    with open(f"{d}/trials.csv") as f:
        return [{k: v for k, v in r.items() if k not in timing} for r in csv.DictReader(f)]
def strip(x):
    if isinstance(x, dict):
        return {k: strip(v) for k, v in x.items() if k not in timing}
    if isinstance(x, list):
        return [strip(v) for v in x]
    return x
ok = True
words = job.split()
if len(words) != 2 or words[0] != "job" or not words[1].isdigit():
    print(f"FAIL the script printed '{job}', not 'job N' with a Slurm job id"); ok = False
a, b = rows(slurm), rows(plain)
if len(a) != 12 or a != b:
    print(f"FAIL trials.csv differs ({len(a)} rows merged, {len(b)} unsharded)"); ok = False
sa = strip(json.load(open(f"{slurm}/summary.json")))
sb = strip(json.load(open(f"{plain}/summary.json")))
if sa != sb:
    print("FAIL summary.json differs"); ok = False
print(f"{'ok' if ok else 'FAIL'}: {job.strip()}, 12 trials in 3 array tasks merged")
sys.exit(0 if ok else 1)
PY
