#!/usr/bin/env bash
# Regenerates the committed golden-vector sets from the shipped device files (docs/vectors.md).
# Usage: vectors/regen.sh   (from anywhere; rewrites vectors/<set>/ in place)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q
bin=target/release/shadesim
rm -rf vectors/*/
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
