#!/usr/bin/env bash
# Wall-clock A/B of two shadesim binaries on the issue-5 job: N interleaved pairs of cold
# `simulate --no-fast-forward --json` runs pinned to one CPU, then the medians of
# `sim_cycles_per_second` and the median of the per-pair ratios B/A (docs/performance.md,
# "Where issue 5 stands (session 8)": with 301 pairs the same binary against itself reads
# 1.000 ± 0.002 on the 2-core VM).
#
#   bash scripts/ab.sh OLD_BINARY NEW_BINARY [PAIRS=301] [CPU=1]
#
# Concurrent measurements serialise on /tmp/shadesim-ab.lock.
set -euo pipefail
if [ $# -lt 2 ]; then
    echo "usage: scripts/ab.sh OLD_BINARY NEW_BINARY [PAIRS] [CPU]" >&2
    exit 2
fi
a=$1
b=$2
n=${3:-301}
cpu=${4:-1}
for x in "$a" "$b"; do
    if [ ! -x "$x" ]; then
        echo "ab.sh: $x is not an executable file" >&2
        exit 2
    fi
done
exec 9>/tmp/shadesim-ab.lock
flock 9
rate() {
    taskset -c "$cpu" "$1" simulate --no-fast-forward --json |
        sed -n 's/.*"sim_cycles_per_second": *\([0-9.e+]*\).*/\1/p'
}
ra=()
rb=()
for _ in $(seq "$n"); do
    ra+=("$(rate "$a")")
    rb+=("$(rate "$b")")
done
python3 - "${ra[*]}" "${rb[*]}" <<'PY'
import statistics as s, sys
a = [float(x) for x in sys.argv[1].split()]
b = [float(x) for x in sys.argv[2].split()]
r = [y / x for x, y in zip(a, b)]
print(f"A median {s.median(a)/1e6:.3f} M  B median {s.median(b)/1e6:.3f} M cycles/s  "
      f"B/A median of {len(r)} pair ratios {s.median(r):.4f}  (max A {max(a)/1e6:.3f}, B {max(b)/1e6:.3f})")
PY
