#!/usr/bin/env bash
# Regenerates the committed golden-vector sets from the shipped device files (docs/vectors.md).
# Usage: vectors/regen.sh   (from anywhere; rewrites vectors/<set>/ in place)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q
bin=target/release/shadesim
find vectors -mindepth 1 -maxdepth 1 -type d ! -name scenes -exec rm -rf {} +
for dev in baseline midline4 parallel4; do
  for m in "gouraud exact" "phong znorm" "adaptive znorm"; do
    set -- $m
    suffix=""; if [ "$2" = znorm ]; then suffix=_znorm; fi
    name="cube-$1$suffix-$dev"
    $bin vectors generate --scene cube --size 32x32 --hw hw/$dev.json \
      --method "$1" --normalize "$2" --out "vectors/$name"
  done
done
$bin vectors generate --scene highlight --size 32x32 --hw hw/baseline.json \
  --method phong --normalize znorm --out vectors/highlight-phong_znorm-baseline
$bin vectors units --hw hw/baseline.json --scene teapot --seed 1 --out vectors/units-baseline
# A round mesh small enough to commit, where the adaptive method mixes flat, Gouraud and Phong.
$bin vectors generate --scene vectors/scenes/ico2.json --size 32x32 --hw hw/midline4.json \
  --method adaptive --normalize znorm --out vectors/ico2-adaptive_znorm-midline4
