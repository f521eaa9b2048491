#!/bin/sh
# Exact resume of examples/train_view_synthesis: a run stopped half way and restarted with the same
# out directory must log the very same training losses and end with the same test metrics as a run
# that never stopped (same seed, same thread count). The trainer's own test checks the same with a
# stand-in net (tests/vision/view_synthesis_trainer_test.cpp); this checks the program end to end.
#   scripts/check_view_synthesis_resume.sh BUILD_DIR DATA_DIR [NET] [STEPS]
#   scripts/check_view_synthesis_resume.sh build data/stereo64/baseline_0.50m cnn_unet 40
set -eu
bin="$1/examples/train_view_synthesis"
data="$2"
net="${3:-cnn_ed}"
steps="${4:-40}"
half=$((steps / 2))
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
common="--data=$data --net=$net --preset=cpu --threads=2 --seed=7 --log_every=5 --checkpoint_every=1000 \
  --train.epochs=3 --train.warmup_epochs=1 --eval.images=16 --samples=2"
"$bin" $common --out="$tmp/a" --max_steps="$steps" >/dev/null 2>&1
"$bin" $common --out="$tmp/b" --max_steps="$half" >/dev/null 2>&1
"$bin" $common --out="$tmp/b" --max_steps="$steps" 2>/dev/null | grep resumed
# The loss records (without the timing field) and the final test metrics must be identical.
python3 - "$tmp/a" "$tmp/b" <<'EOF'
import json, sys
def losses(d):
    out = []
    for line in open(d + "/log.jsonl"):
        r = json.loads(line)
        if "loss" in r:
            r.pop("images_per_s")
            out.append(r)
    return out
a, b = losses(sys.argv[1]), losses(sys.argv[2])
sa = json.load(open(sys.argv[1] + "/summary.json"))["test"]
sb = json.load(open(sys.argv[2] + "/summary.json"))["test"]
print(f"{len(a)} loss records each; last: {a[-1]['loss']!r} vs {b[-1]['loss']!r}; test PSNR {sa['psnr']!r} vs {sb['psnr']!r}")
if a != b or sa != sb:
    print("RESUME MISMATCH")
    sys.exit(1)
print("resume exact")
EOF
