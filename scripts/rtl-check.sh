#!/usr/bin/env bash
# Runs every unit's RTL (hw/rtl/) against a vector set, or every set under a directory, and
# compares every output word (docs/rtl.md). Usage:
#   scripts/rtl-check.sh DIR [icarus|verilator|both]
# Exit 0 only if every word of every stream matches in every simulator asked for; a mismatch
# prints "FAIL: <stream> line <n>: field <f>: expected <e>, got <g>". One testbench
# (hw/rtl/tb_units.v) serves all units; it is built once per simulator and per distinct
# (params.vh, fields.svh) pair, cached under $RTL_BUILD (default: a temporary directory).
# $RTL_DIR overrides hw/rtl (a corrupted copy, in tests); $SHADESIM the shadesim binary.
set -u
here=$(cd "$(dirname "$0")/.." && pwd)
dir=${1:?usage: rtl-check.sh DIR [icarus|verilator|both]}
sim=${2:-both}
case $sim in icarus|verilator|both) ;; *) echo "rtl-check: simulator must be icarus, verilator or both, not '$sim'" >&2; exit 2;; esac
rtl=${RTL_DIR:-$here/hw/rtl}
shadesim=${SHADESIM:-$here/target/release/shadesim}
[ -x "$shadesim" ] || shadesim=$(command -v shadesim || true)
if [ -z "$shadesim" ]; then echo "rtl-check: no shadesim binary (cargo build --release)" >&2; exit 2; fi
build=${RTL_BUILD:-$(mktemp -d "${TMPDIR:-/tmp}/shadesim-rtl.XXXXXX")}
mkdir -p "$build"
sims=$sim; [ "$sim" = both ] && sims="icarus verilator"
for s in $sims; do
  t=$([ "$s" = icarus ] && echo iverilog || echo verilator)
  command -v $t >/dev/null || { echo "rtl-check: $t is not installed" >&2; exit 2; }
done
# Units: id, input stream, expected stream.
units="1 normalizer.in normalizer.out
2 znorm_level.in znorm_level.out
3 znorm_node.in znorm_node.out
4 diffuse.in diffuse.out
5 specular.in specular.out
6 pow.in pow.out
7 lighting.in lighting.out
8 depth.in depth.out
9 div.in div.out
10 interpolator.in interpolator.out"
files="fx_requant.v fx_pipe.v fx_udiv.v fx_isqrt.v fx_rsqrt.v fx_sqrt.v fx_recip.v fx_dot3.v
normalizer.v znorm_level.v znorm_node.v diffuse.v specular.v pow_sqmul.v lighting.v
depth_test.v plane_div.v span_interp.v tb_units.v"
srcs=""; for f in $files; do srcs="$srcs $rtl/$f"; done
# Every unit lint-clean under Verilator's -Wall (no lint_off pragmas in hw/rtl).
if [ "$sim" != icarus ]; then
  lib=""; for f in $files; do case $f in fx_*) lib="$lib $rtl/$f";; esac; done
  for top in normalizer znorm_level znorm_node diffuse specular pow_sqmul lighting depth_test plane_div span_interp; do
    extra=""; [ $top = lighting ] && extra="$rtl/diffuse.v $rtl/specular.v $rtl/pow_sqmul.v"
    if ! lint=$(verilator --lint-only -Wall --top-module $top $lib $extra "$rtl/$top.v" 2>&1); then
      echo "FAIL: $top.v is not lint-clean under verilator -Wall:"; printf '%s\n' "$lint" | head -20; exit 1
    fi
  done
  echo "lint: every unit clean under verilator --lint-only -Wall"
fi
if [ -f "$dir/manifest.json" ]; then sets=$dir; else sets=$(find "$dir" -mindepth 1 -maxdepth 1 -type d -exec test -f {}/manifest.json \; -print | sort); fi
[ -n "$sets" ] || { echo "rtl-check: $dir holds no vector set (no manifest.json)" >&2; exit 2; }
fail=0; runs=0
for set in $sets; do
  params=$build/params.$$.vh
  if ! "$shadesim" rtl params --hw "$set/device.json" --out "$params"; then fail=1; continue; fi
  key=$(cat "$params" "$set/fields.svh" $srcs | grep -v "^//" | sha256sum | cut -c1-16)
  mkdir -p "$build/$key"
  mv "$params" "$build/$key/params.vh"
  cp "$set/fields.svh" "$build/$key/fields.svh"
  kind=$(grep -o 'localparam integer P_POW_KIND = [0-9]*' "$build/$key/params.vh" | grep -o '[0-9]*$')
  for s in $sims; do
    exe=$build/$key/tb-$s
    if [ ! -x "$exe" ]; then
      # Built under this process's names and renamed into place: concurrent runs sharing a
      # cache never see a half-written testbench.
      if [ "$s" = icarus ]; then
        iverilog -g2012 -DPARAMS="\"$build/$key/params.vh\"" -DFIELDS="\"$build/$key/fields.svh\"" \
          -o "$exe.vvp.$$" $srcs > "$build/$key/build-$s.log" 2>&1 &&
          mv "$exe.vvp.$$" "$exe.vvp" &&
          printf '#!/bin/sh\nexec vvp -n "%s" "$@"\n' "$exe.vvp" > "$exe.$$" && chmod +x "$exe.$$" &&
          mv "$exe.$$" "$exe"
      else
        verilator --binary --timing -j 2 -Wno-fatal -Wno-lint -Wno-style --top-module tb_units \
          -DPARAMS="\"$build/$key/params.vh\"" -DFIELDS="\"$build/$key/fields.svh\"" \
          --Mdir "$build/$key/obj-$s.$$" -o "$exe.$$" $srcs > "$build/$key/build-$s.log" 2>&1 &&
          mv "$exe.$$" "$exe" && rm -rf "$build/$key/obj-$s.$$"
      fi
      if [ ! -x "$exe" ]; then echo "FAIL: $s build for $set (log $build/$key/build-$s.log):"; tail -20 "$build/$key/build-$s.log"; fail=1; continue; fi
    fi
    while read -r id ins outs; do
      [ -f "$set/$ins.hex" ] && [ -f "$set/$outs.hex" ] || continue
      if [ "$kind" != 1 ] && { [ "$id" = 6 ] || [ "$id" = 7 ]; }; then
        echo "SKIP: $set $outs: the device's pow unit is not square-and-multiply (no RTL)"; continue
      fi
      out=$("$exe" +UNIT=$id +IN="$set/$ins.hex" +OUT="$set/$outs.hex" \
        +NIN=$(wc -l < "$set/$ins.hex") +NOUT=$(wc -l < "$set/$outs.hex") \
        +CONST="$set/frame.const.hex" +STREAM="$outs" 2>&1)
      rc=$?
      runs=$((runs + 1))
      line=$(printf '%s\n' "$out" | grep -m1 -E '^(PASS|FAIL)' || true)
      if [ $rc -ne 0 ] || ! printf '%s\n' "$out" | grep -q '^PASS'; then
        echo "FAIL [$s] $(basename "$set"): ${line:-$(printf '%s\n' "$out" | tail -3)}"; fail=1
      else
        echo "ok   [$s] $(basename "$set"): $line"
      fi
    done <<< "$units"
  done
done
[ $runs -gt 0 ] || { echo "rtl-check: no unit stream found under $dir" >&2; exit 2; }
[ $fail -eq 0 ] && echo "rtl-check: every word matches ($runs runs)"
exit $fail
