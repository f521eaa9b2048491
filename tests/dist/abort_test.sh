#!/usr/bin/env bash
# tests/dist/abort_test.sh MPIEXEC MPI_TEST: a rank that throws ends the whole job, with its message,
# within seconds, while the other rank waits in a barrier (dist::run_ranks -> MPI_Abort; no hang).
set -uo pipefail
mpiexec="$1" prog="$2"
start=$SECONDS
out="$(timeout 60 "$mpiexec" -np 2 --oversubscribe "$prog" --abort-demo 2>&1)"
rc=$? took=$((SECONDS - start))
if [[ $rc -eq 0 || $rc -eq 124 || "$out" != *"rank 1 of 2: rank 1 failed on purpose"* || $took -gt 30 ]]; then
    echo "FAIL: exit $rc after $took s (expected non-zero, under 30 s, with rank 1's message):"
    echo "$out"
    exit 1
fi
echo "ok: the job ended in $took s with exit $rc and rank 1's message"
