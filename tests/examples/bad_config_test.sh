#!/usr/bin/env bash
# tests/examples/bad_config_test.sh BIN_DIR: every example program refuses a zero or empty value
# before it writes anything, and a run that cannot resume leaves its --out as it was (issue 18:
# --eval_every=0 was a SIGFPE and --seeds=[] a SIGSEGV, after config.json had been overwritten).
set -uo pipefail
bin="$1"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
fails=0
# expect_refusal NAME PROGRAM ARGS...: exit status 1 or 2 (examples/cli.hpp's usage error, not a
# signal), a [parallax.io.*] message, no $tmp/NAME made.
expect_refusal() {
    local name="$1" prog="$2"; shift 2
    [[ -x "$bin/$prog" ]] || { echo "skip: $prog not built"; return; }
    local out
    out="$("$bin/$prog" "$@" --out="$tmp/$name" 2>&1)"
    local rc=$?
    if [[ ($rc -ne 1 && $rc -ne 2) || "$out" != *"[parallax.io."* || -e "$tmp/$name" ]]; then
        echo "FAIL: $prog $* (exit $rc, $( [[ -e "$tmp/$name" ]] && echo "wrote $tmp/$name" || echo "wrote nothing")): $out"
        fails=$((fails + 1))
    else
        echo "ok: $prog $*: ${out##*] }"
    fi
}
expect_refusal p1 pipeline --ceiling.eval_every=0
expect_refusal p2 pipeline --ceiling.seeds=[]
expect_refusal p3 pipeline --view_synthesis.seeds=[1,1]
expect_refusal p4 pipeline --view_synthesis.agent.n_envs=0
expect_refusal n1 train_navigation --eval_every=0
expect_refusal n2 train_navigation --seeds=[]
expect_refusal n3 train_navigation --steps=0
expect_refusal v1 train_view_synthesis --log_every=0
expect_refusal v2 train_view_synthesis --checkpoint_every=0
expect_refusal v3 train_view_synthesis --train.batch=0
expect_refusal d1 make_stereo_dataset --pairs_per_scene=0
expect_refusal d2 make_stereo_dataset --baselines=[]
expect_refusal f1 fly --frame_every=0
expect_refusal r1 render_scene --size=0
# The depth study reads --kitti before it trains anything (a wrong root used to fail after the training).
if [[ -x "$bin/make_stereo_dataset" ]]; then
    "$bin/make_stereo_dataset" --size=64 --train=4 --test=2 --baselines=[0.5] --threads=1 --out="$tmp/data" >/dev/null 2>&1
    expect_refusal s1 reproduce_view_synthesis --study=depth --data="$tmp/data" --kitti="$tmp/no_kitti"
fi

# A checkpoint the config cannot resume: the run fails, and config.json and stereo.png stay as they were.
if [[ -x "$bin/pipeline" ]]; then
    out="$tmp/resume"
    mkdir -p "$out/ground_truth_depth/seed_1"  # the pipeline's first agent
    echo '{"written": "by an earlier run"}' > "$out/ground_truth_depth/config.json"
    printf 'not a checkpoint' > "$out/ground_truth_depth/seed_1/checkpoint.bin"
    msg="$("$bin/pipeline" --out="$out" 2>&1)"
    rc=$?
    if [[ $rc -ne 1 || "$(cat "$out/ground_truth_depth/config.json")" != '{"written": "by an earlier run"}' || -e "$out/stereo.png" ||
          -e "$out/view_synthesis" || "$msg" != *checkpoint.bin* ]]; then
        echo "FAIL: pipeline with an unusable checkpoint (exit $rc): $msg; $(ls "$out")"
        fails=$((fails + 1))
    else
        echo "ok: pipeline with an unusable checkpoint: nothing rewritten (${msg##*] })"
    fi
fi
echo "bad_config_test: $fails failed"
[[ $fails -eq 0 ]]
