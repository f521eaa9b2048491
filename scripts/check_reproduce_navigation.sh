#!/bin/sh
# examples/reproduce_navigation end to end, on the ground-truth-depth setup (no net, seconds): a study
# stopped by --time-budget after its first rollout and run again with the same --out, and the same
# study split into --shard=0/2 and --shard=1/2 then reported with --report-only, and (when the program
# is built with MPI) the study under mpirun with 2 ranks, each with its own --out so that rank 0 must
# gather rank 1's results (Open MPI's MPMD form "-np 1 A : -np 1 B"), must give the report of one
# uninterrupted run (curves and final evaluations, bit for bit in the JSON).
#   scripts/check_reproduce_navigation.sh BUILD_DIR
set -eu
bin="$1/examples/reproduce_navigation"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
common="--study=extractors --setups=[\"ground_truth_depth\"] --resolution=32 --seeds=[1,2] --steps=96 --threads=1 --progress=false \
  --agent.n_envs=2 --agent.ppo.n_steps=16 --agent.ppo.n_epochs=2 --eval_every=64 --eval_episodes=2 --final_episodes=2 --checkpoint_every=1 --episode_seconds=3"
"$bin" $common --out="$tmp/whole" >/dev/null
"$bin" $common --out="$tmp/resumed" --time_budget=0.001 >"$tmp/first.log"
grep -q "time budget spent" "$tmp/first.log"
"$bin" $common --out="$tmp/resumed" >"$tmp/second.log"  # (not piped into grep -q: its early exit would kill the run)
grep -q "resumed at step" "$tmp/second.log"
"$bin" $common --out="$tmp/sharded" --shard=0/2 >/dev/null
"$bin" $common --out="$tmp/sharded" --shard=1/2 >/dev/null
"$bin" $common --out="$tmp/sharded" --report_only >/dev/null
if command -v mpirun >/dev/null 2>&1 && ldd "$bin" | grep -q libmpi; then
    OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 mpirun --oversubscribe -np 1 "$bin" $common --out="$tmp/mpi" \
        : -np 1 "$bin" $common --out="$tmp/mpi_rank1" >/dev/null
fi
python3 - "$tmp" <<'PY'
import json, sys
def rows(name):
    r = json.load(open(f"{sys.argv[1]}/{name}/extractors.json"))["rows"]
    return [{k: row[k] for k in ("setup", "seeds_finished", "final", "curve")} for row in r]
whole, resumed, sharded = rows("whole"), rows("resumed"), rows("sharded")
assert whole[0]["seeds_finished"] == 2, whole
assert len(whole[0]["curve"]["steps"]) >= 2, whole
print("final progress", whole[0]["final"]["progress"], resumed[0]["final"]["progress"], sharded[0]["final"]["progress"])
if whole != resumed:
    sys.exit("RESUME MISMATCH")
if whole != sharded:
    sys.exit("SHARD MISMATCH")
import os
if os.path.exists(f"{sys.argv[1]}/mpi/extractors.json"):
    if whole != rows("mpi"):
        sys.exit("MPI MISMATCH")
    print("mpirun -np 2 exact")
print("resume and shards exact")
PY
