#!/bin/sh
# Exact resume of examples/reproduce_view_synthesis: a study stopped by --time-budget after every
# single training step (the program always takes one step per session) and re-run with the same --out
# until it finishes must write the same report (every row, curve point and reference row; timings
# aside) as a run that never stopped; a setup finished in an earlier session is reported even when
# an earlier setup of the study stops on the budget; the depth study's KITTI row is eval_depth's.
# Registered with ctest; about 15 s on 2 cores.
#   scripts/check_reproduce_view_synthesis_resume.sh BUILD_DIR
set -eu
bin="$1/examples/reproduce_view_synthesis"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$1/examples/make_stereo_dataset" --size=64 --train=24 --test=8 --baselines=[0.5] --threads=2 --out="$tmp/data" >/dev/null 2>&1
common="--study=architectures --data=$tmp/data --nets=[\"cnn_ed\"] --pairs=[24,8] --epochs=2 --warmup_epochs=1 --threads=2 \
  --curve_images=4 --figure_pairs=2"
"$bin" $common --out="$tmp/a" >/dev/null
n=0
while :; do
    rc=0
    "$bin" $common --out="$tmp/b" --time-budget=1e-9 >"$tmp/session.log" || rc=$?
    n=$((n + 1))
    [ "$rc" -eq 0 ] && break
    if [ "$rc" -ne 3 ]; then cat "$tmp/session.log"; echo "session $n failed (exit $rc)"; exit 1; fi
    if [ "$n" -ge 40 ]; then echo "no end after 40 sessions"; exit 1; fi
done
grep -q "resumed" "$tmp/session.log" || { echo "the last session did not resume"; exit 1; }
[ "$n" -ge 3 ] || { echo "the time budget never stopped the run ($n sessions)"; exit 1; }
two="--study=architectures --data=$tmp/data --nets=[\"cnn_ed\",\"swin_ed\"] --pairs=[24,8] --epochs=1 --warmup_epochs=1 --threads=1 \
  --curve_images=4 --figure_pairs=2"
"$bin" $two --out="$tmp/one" >/dev/null
# A later setup finished in an earlier session is reported even when an earlier one stops on the budget.
cp -r "$tmp/one" "$tmp/late" && rm -r "$tmp/late/runs/cnn_ed_"*
rc=0
"$bin" $two --out="$tmp/late" --time-budget=1e-9 >"$tmp/session.log" || rc=$?
[ "$rc" -eq 3 ] || { cat "$tmp/session.log"; echo "the stopped study exited $rc, not 3"; exit 1; }
# The depth study's KITTI row (tests/data/kitti_tiny, two frames) is eval_depth's real-pair row; without
# --kitti the report says what it needs.
kitti="$(dirname "$0")/../tests/data/kitti_tiny"
printf '2011_09_26/2011_09_26_drive_0001_sync 0 l\n2011_09_26/2011_09_26_drive_0001_sync 5 l\n' > "$tmp/split.txt"
depth="--study=depth --data=$tmp/data --nets=[\"cnn_ed\"] --pairs=[24,8] --epochs=1 --warmup_epochs=1 --threads=1 --curve_images=4 --figure_pairs=2"
"$bin" $depth --out="$tmp/depth" >/dev/null
grep -q "Needs KITTI" "$tmp/depth/depth.md" || { echo "the depth report without --kitti does not say it needs KITTI"; exit 1; }
"$bin" $depth --out="$tmp/depth" --kitti="$kitti" --kitti_split="$tmp/split.txt" --kitti_disparities=8 >/dev/null
"$1/examples/eval_depth" --kitti "$kitti" --split "$tmp/split.txt" --num-disparities 8 --threads 1 --json "$tmp/eval_depth.json" >/dev/null
if command -v mpirun >/dev/null 2>&1 && ldd "$bin" | grep -q libmpi; then
    OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 mpirun --oversubscribe -np 1 "$bin" $two --out="$tmp/mpi" \
        : -np 1 "$bin" $two --out="$tmp/mpi_rank1" >/dev/null
fi
python3 - "$tmp/a/architectures.json" "$tmp/b/architectures.json" "$n" <<'PY'
import json, os, sys
def strip(j):  # timings differ between runs by nature
    if isinstance(j, dict): return {k: strip(v) for k, v in j.items() if k not in ("timing",)}
    if isinstance(j, list): return [strip(v) for v in j]
    return j
a, b = (strip(json.load(open(p))) for p in sys.argv[1:3])
rows = [r for d in a["datasets"] for r in d["rows"]]
net = [r for r in rows if "net" in r][0]
print(f"{sys.argv[3]} sessions; {len(rows)} rows; {len(net['curve'])} curve points; net test PSNR "
      f"{net['test']['psnr']!r} vs {[r for d in b['datasets'] for r in d['rows'] if 'net' in r][0]['test']['psnr']!r}")
if a != b or not a["finished"]:
    print("RESUME MISMATCH")
    sys.exit(1)
print("resume exact")
d = os.path.dirname(os.path.dirname(sys.argv[1]))
k = json.load(open(f"{d}/depth/depth.json"))["kitti"]
e = json.load(open(f"{d}/eval_depth.json"))["rows"][0]
if k["status"] != "measured" or k["frames"] != 2 or any(k["real_right"][m] != e[m] for m in ("abs_rel", "sq_rel", "rmse", "rmse_log", "a1", "a2", "a3")):
    print("THE DEPTH STUDY'S KITTI ROW IS NOT EVAL_DEPTH'S", k, e)
    sys.exit(1)
print(f"depth study: KITTI real-pair row = eval_depth's (abs rel {e['abs_rel']:.3f} on the 2-frame fixture)")
one, late = (json.load(open(f"{d}/{n}/architectures.json")) for n in ("one", "late"))
late_rows = {r["net"]: r for r in late["datasets"][0]["rows"] if "net" in r}
one_swin = [r for r in one["datasets"][0]["rows"] if r.get("net") == "swin_ed"][0]
if late_rows["cnn_ed"].get("finished") is not False or strip(late_rows["swin_ed"]) != strip(one_swin) or late["finished"]:
    print("A FINISHED LATER SETUP IS NOT REPORTED AFTER A BUDGET STOP")
    sys.exit(1)
print("budget stop: the later finished setup is reported, the stopped one is not finished")
if os.path.exists(f"{d}/mpi/architectures.json"):
    one, mpi = (strip(json.load(open(f"{d}/{n}/architectures.json"))) for n in ("one", "mpi"))
    if one != mpi or not one["finished"] or not os.path.exists(f"{d}/mpi_rank1/runs"):
        print("MPI SHARDING MISMATCH")
        sys.exit(1)
    print("mpirun -np 2 sharded: the one-process report")
PY
