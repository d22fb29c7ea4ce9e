#!/usr/bin/env bash
# Builds a profile-guided (PGO) release binary of shadesim: an instrumented build runs a training
# set of simulations, llvm-profdata merges the profiles, and a second release build uses them.
# The binary computes exactly what `cargo build --release` gives (PGO changes code layout,
# inlining and branch order, never arithmetic); it is only faster. See docs/performance.md.
#
#   bash scripts/pgo-build.sh            # prints the path of the PGO binary
#
# Needs rustup's llvm-tools component (installed here if missing) for an llvm-profdata that
# reads the profiles of this rustc's LLVM.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
out=$root/target/pgo

profdata() {
    find "$(rustc --print sysroot)" -name llvm-profdata -type f 2>/dev/null | head -n 1
}
if [ -z "$(profdata)" ]; then
    echo "pgo-build: installing rustup's llvm-tools component (for llvm-profdata)" >&2
    rustup component add llvm-tools >&2
fi
llvm_profdata=$(profdata)
if [ -z "$llvm_profdata" ]; then
    echo "pgo-build: no llvm-profdata in $(rustc --print sysroot) after installing llvm-tools" >&2
    exit 1
fi

rm -rf "$out/data"
mkdir -p "$out/data"
echo "pgo-build: instrumented build" >&2
RUSTFLAGS="-Cprofile-generate=$out/data" cargo build --release --target-dir "$out/gen" >&2
gen=$out/gen/release/shadesim

# Training set: the default job first (the figure issue 5 asks for), then the other methods and
# shipped devices on the same scene, so the profile is not the default's alone.
echo "pgo-build: training runs" >&2
"$gen" simulate --no-fast-forward --json >/dev/null
"$gen" simulate --json >/dev/null
for m in flat gouraud phong; do
    "$gen" simulate --method "$m" --json >/dev/null
done
"$gen" simulate --normalize exact --json >/dev/null
for hw in baseline parallel4 iterative pipelined; do
    "$gen" simulate --hw "hw/$hw.json" --json >/dev/null
done
"$gen" throughput --model reference --scene teapot --size 512x512 --method adaptive \
    --normalize znorm --repeat 1 >/dev/null

"$llvm_profdata" merge -o "$out/shadesim.profdata" "$out"/data/*.profraw
echo "pgo-build: optimised build" >&2
RUSTFLAGS="-Cprofile-use=$out/shadesim.profdata" cargo build --release --target-dir "$out/use" >&2
echo "$out/use/release/shadesim"
