#!/usr/bin/env bash
# Run one pytest file N times in a row and count the runs that failed (flake hunting).
# Usage: bash scripts/repeat_tests.sh N test/test_ros_env.py [more pytest args]
#   Load the machine first to test under load, e.g. another process busy on one core:
#   python -c 'while True: pass' &   (and kill that PID afterwards)
set -uo pipefail
cd "$(dirname "$0")/.."
N=$1; shift
PY=${PYTHON:-.venv/bin/python}
fails=0
for i in $(seq 1 "$N"); do
    out=$("$PY" -m pytest -q -p no:cacheprovider "$@" 2>&1)
    rc=$?
    last=$(printf '%s\n' "$out" | tail -1)
    if [ $rc -ne 0 ]; then
        fails=$((fails + 1))
        printf '%s\n' "$out" | grep -E "^E " | head -4
        printf '%s\n' "$out" | grep -E "^(FAILED|ERROR) "
    fi
    echo "run $i/$N: rc=$rc $last (load $(cut -d' ' -f1 /proc/loadavg))"
done
echo "$* : $fails of $N runs failed"
