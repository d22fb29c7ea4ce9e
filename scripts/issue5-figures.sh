#!/usr/bin/env bash
# The figures issue 5's speed criterion asks for, for one or more shadesim binaries, on one CPU:
# the machine; the reference's fragments/s on the default scene and method; the device's
# simulated cycles/s and its pixels/s against the reference's, with and without fast-forward
# (`throughput --model device --repeat 31`, twice per binary, interleaved); N cold
# `simulate --no-fast-forward --json` processes per binary (the criterion's own command),
# interleaved; and, with --callgrind, instructions per simulated cycle of the cycle loop.
#
#   bash scripts/issue5-figures.sh [--cold N] [--cpu C] [--callgrind] BINARY...
#
# The host is shared: compare binaries only within one run of this script.
set -euo pipefail
cold=11
cpu=1
cg=0
bins=()
while [ $# -gt 0 ]; do
    case $1 in
        --cold) cold=$2; shift 2 ;;
        --cpu) cpu=$2; shift 2 ;;
        --callgrind) cg=1; shift ;;
        *) bins+=("$1"); shift ;;
    esac
done
if [ ${#bins[@]} -eq 0 ]; then
    echo "usage: scripts/issue5-figures.sh [--cold N] [--cpu C] [--callgrind] BINARY..." >&2
    exit 2
fi
for b in "${bins[@]}"; do
    if [ ! -x "$b" ]; then
        echo "issue5-figures.sh: $b is not an executable file" >&2
        exit 2
    fi
done
exec 9>/tmp/shadesim-ab.lock
flock 9
run() { taskset -c "$cpu" "$@"; }
echo "machine: $(nproc) CPUs, $(sed -n 's/^model name[^:]*: //p' /proc/cpuinfo | head -1); pinned to CPU $cpu; $(date -u +%FT%TZ)"
ref() {
    run "${bins[0]}" throughput --model reference --scene teapot --size 512x512 --method adaptive \
        --normalize znorm --repeat 9 2>&1 | awk '/M fragments\/s/ && !done {sub(/^ */, ""); print "reference (repeat 9): " $0; done = 1}'
}
ref
for rep in 1 2; do
    for b in "${bins[@]}"; do
        echo "-- $b, throughput round $rep"
        run "$b" throughput --model device --repeat 31 2>&1 |
            grep -E 'reference M frag|M cycles/s, loop|M cycles/s, end|no fast-forward: |fast-forward: |device, ' |
            sed 's/^ */   /'
    done
done
declare -A rates
for _ in $(seq "$cold"); do
    for b in "${bins[@]}"; do
        r=$(run "$b" simulate --no-fast-forward --json |
            sed -n 's/.*"sim_cycles_per_second": *\([0-9.e+]*\).*/\1/p')
        rates[$b]="${rates[$b]:-} $r"
    done
done
for b in "${bins[@]}"; do
    python3 - "$b" "${rates[$b]}" <<'PY'
import statistics as s, sys
v = [float(x) for x in sys.argv[2].split()]
print(f"cold simulate --no-fast-forward ({len(v)} runs) {sys.argv[1]}: median {s.median(v)/1e6:.3f} M cycles/s, "
      f"max {max(v)/1e6:.3f}, min {min(v)/1e6:.3f}")
PY
done
ref
if [ "$cg" = 1 ]; then
    for b in "${bins[@]}"; do
        d=$(mktemp -d)
        (cd "$d" && valgrind --tool=callgrind --dump-instr=no "$b" simulate --no-fast-forward --json >out.json 2>/dev/null)
        # (Files, not pipes into `grep -m1`/`head`: their early exit would fail the pipeline.)
        callgrind_annotate --inclusive=yes "$d"/callgrind.out.* >"$d/inc.txt" 2>/dev/null
        ir=$(awk '/Device::run_with \[/ {gsub(",", "", $1); print $1; exit}' "$d/inc.txt")
        cycles=$(awk -F'[:,]' '/"cycles":/ {gsub(/ /, "", $2); print $2; exit}' "$d/out.json")
        echo "callgrind $b: Device::run_with $ir instructions, $((ir / cycles)) per simulated cycle ($cycles cycles)"
        rm -rf "$d"
    done
fi
