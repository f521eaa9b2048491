#!/bin/sh
# examples/train_view_synthesis data-parallel under mpirun, end to end on a small generated dataset:
# 2 ranks (each its share of every batch of 8) must log the losses and reach the test metrics of one
# process with the whole batch, to float rounding (the gradients' sums are added in another order;
# the Swin encoder-decoder has LayerNorm and DropPath, whose noise the ranks draw per global pair), and
# a 2-rank run stopped half way and restarted, and one killed once its first checkpoint exists and
# restarted, must give the uninterrupted 2-rank run's numbers exactly.
# Registered as a test when the examples are built with MPI (examples/CMakeLists.txt).
#   scripts/check_view_synthesis_mpi.sh BUILD_DIR
set -eu
bin="$1/examples/train_view_synthesis"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$1/examples/make_stereo_dataset" --quiet --size=64 --train=48 --test=8 --baselines=[0.5] --threads=1 --out="$tmp/data" >/dev/null
common="--data=$tmp/data/baseline_0.50m --net=swin_ed --threads=1 --seed=5 --log_every=1 --checkpoint_every=1000 --quiet \
  --train.epochs=2 --train.warmup_epochs=1 --samples=0"
mpi="env OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 mpirun --oversubscribe -np 2"  # CI runs as root
"$bin" $common --out="$tmp/one" >/dev/null
$mpi "$bin" $common --out="$tmp/two" >/dev/null
$mpi "$bin" $common --out="$tmp/resumed" --max_steps=6 >/dev/null
$mpi "$bin" $common --out="$tmp/resumed" | grep -q "resumed from"
# Killed: mpirun terminated (SIGTERM, as a batch scheduler does) once the first checkpoint exists,
# checkpointing every step; the re-run resumes from whatever checkpoint survived.
$mpi "$bin" $common --out="$tmp/killed" --checkpoint_every=1 >/dev/null 2>&1 &
job=$!
while [ ! -f "$tmp/killed/checkpoint.bin" ] && kill -0 $job 2>/dev/null; do sleep 0.05; done
kill -TERM $job 2>/dev/null || true
wait $job || true
$mpi "$bin" $common --out="$tmp/killed" --checkpoint_every=1 >"$tmp/killed.log"
killed_at=$(sed -n 's/^resumed from .* at step \([0-9]*\)$/\1/p' "$tmp/killed.log")
python3 - "$tmp" "$killed_at" <<'PY'
import json, sys
def run(name):
    recs = [json.loads(l) for l in open(f"{sys.argv[1]}/{name}/log.jsonl")]
    for r in recs:
        r.pop("images_per_s", None)
    return recs, json.load(open(f"{sys.argv[1]}/{name}/summary.json"))
(one, s1), (two, s2), (res, s3), (kil, s4) = run("one"), run("two"), run("resumed"), run("killed")
assert s2["mpi_ranks"] == 2 and s1["mpi_ranks"] == 1, (s1["mpi_ranks"], s2["mpi_ranks"])
assert len(one) == len(two) == 14, (len(one), len(two))  # 12 steps and 2 evaluations
worst = max(abs(a[k] - b[k]) / abs(a[k]) for a, b in zip(one, two) for k in ("loss", "test_psnr", "test_ssim") if k in a)
print(f"1 process vs 2 ranks: worst relative difference {worst:.2e} over {len(one)} records; "
      f"test PSNR {s1['test']['psnr']:.6f} vs {s2['test']['psnr']:.6f}")
if worst > 1e-6:
    sys.exit("2 RANKS DIFFER FROM 1 PROCESS")
if res != two or s3["test"] != s2["test"]:
    sys.exit("2-RANK RESUME MISMATCH")
if kil != two or s4["test"] != s2["test"]:
    sys.exit("2-RANK RESUME AFTER A KILL MISMATCH")
at = sys.argv[2]
print(f"2-rank resume exact, also after a kill (resumed at step {at or 'none: killed before its first checkpoint was complete'} of 12)")
PY
