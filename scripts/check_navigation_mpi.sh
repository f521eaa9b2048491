#!/bin/sh
# examples/train_navigation data-parallel under mpirun, end to end (the end-to-end CNN encoder, 64x64
# indoor, seconds): 2 ranks of 2 environments each must give one process with 4 environments to the
# last bit (training log, evaluations, final episodes and masked rows), and a 2-rank run stopped after
# 128 steps and resumed must give the uninterrupted run's numbers; each rank steps its own
# environments and all run the same PPO update on the gathered rollout (rl/nav_ppo.hpp). Short
# episodes (env.time_limit) so that time-limit truncation and its bootstrap happen. Then the view-
# synthesis agent (an auxiliary trainer on its own thread, its gradients all-reduced over a second
# communicator; BatchNorm makes it the one-process agent only up to per-rank batch statistics): two
# 2-rank runs must give the same numbers, and its auxiliary loss must be finite. (Its resume is the
# same code path as above; the stop-at-128 trick does not apply, the trainer's lr schedule spans --steps.)
# Registered as a test when the examples are built with MPI (examples/CMakeLists.txt).
#   scripts/check_navigation_mpi.sh BUILD_DIR
set -eu
bin="$1/examples/train_navigation"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
common="--extractor=none --resolution=64 --steps=192 --seeds=[3] --threads=1 --progress=false --eval_every=64 --eval_episodes=2 \
  --final_episodes=2 --checkpoint_every=1 --agent.ppo.n_steps=16 --agent.ppo.batch_size=32 --agent.ppo.n_epochs=2 --env.time_limit=2"
mpi="env OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 mpirun --oversubscribe -np 2"  # CI runs as root
"$bin" $common --agent.n_envs=4 --out="$tmp/one" >/dev/null
$mpi "$bin" $common --agent.n_envs=2 --out="$tmp/two" >/dev/null
# Stopped at 128 steps: a finished 128-step run whose result is then removed, so that the 192-step run
# resumes from its last checkpoint (constant learning rate, no auxiliary task: the step count changes
# nothing else; 128 is an evaluation step of both).
$mpi "$bin" $common --agent.n_envs=2 --out="$tmp/resumed" --steps=128 >/dev/null
rm "$tmp/resumed/seed_3/result.json"
$mpi "$bin" $common --agent.n_envs=2 --out="$tmp/resumed" >"$tmp/resumed.log"
grep -q "resumed at step 128" "$tmp/resumed.log"
vs="--extractor=view_synthesis --agent.n_envs=2 --agent.aux.every=4 --agent.aux.batch=4 --threads=2"
$mpi "$bin" $common $vs --out="$tmp/vs" >/dev/null
$mpi "$bin" $common $vs --out="$tmp/vs_again" >/dev/null
python3 - "$tmp" <<'PY'
import json, math, sys
def run(name):
    log = [json.loads(l) for l in open(f"{sys.argv[1]}/{name}/seed_3/log.jsonl")]
    for r in log:
        r.pop("seconds", None)
    result = json.load(open(f"{sys.argv[1]}/{name}/seed_3/result.json"))
    result.pop("seconds", None)
    return log, result
(l1, r1), (l2, r2), (l3, r3) = run("one"), run("two"), run("resumed")
train = [r for r in l1 if r["type"] == "train"]
assert len(train) == 3 and train[-1]["steps"] == 192, train
assert any(r["episodes"] > 0 for r in train), "no episode ended: the truncation path went untested"
print(f"{len(l1)} log records; final progress {r1['final_episodes'][0]['progress']!r} vs {r2['final_episodes'][0]['progress']!r}")
if l1 != l2 or r1 != r2:
    sys.exit("2 RANKS x 2 ENVS DIFFER FROM 1 PROCESS x 4 ENVS")
if l3 != l2 or r3 != r2:
    sys.exit("2-RANK RESUME MISMATCH")
print("2 ranks x 2 envs = 1 process x 4 envs, bit for bit; 2-rank resume exact")
(lv, rv), (lr, rr) = run("vs"), run("vs_again")
aux = [r["aux_loss"] for r in lv if r["type"] == "train"]
assert all(a is not None and math.isfinite(a) for a in aux), aux
if lv != lr or rv != rr:
    sys.exit("VIEW-SYNTHESIS ON 2 RANKS IS NOT DETERMINISTIC")
print(f"view synthesis on 2 ranks: aux loss {aux[0]:.4f} -> {aux[-1]:.4f}; the same numbers twice")
PY
