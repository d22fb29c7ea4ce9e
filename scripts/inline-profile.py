#!/usr/bin/env python3
"""Instructions per source line through inlined code, from a callgrind run.

The cycle loop (`Device::run_with`) inlines every unit's tick, so callgrind's per-function
view puts most of it under one name, and its per-file view mixes the units. This script
attributes each instruction's count (callgrind `--dump-instr=yes`) to its inline chain
(`addr2line -i`), so a line of the loop gets the instructions of everything inlined at it.

    valgrind --tool=callgrind --dump-instr=yes --dump-line=no \\
        --callgrind-out-file=/tmp/cg.out BINARY simulate --no-fast-forward --json
    python3 scripts/inline-profile.py /tmp/cg.out BINARY                       # run_with's lines
    python3 scripts/inline-profile.py /tmp/cg.out BINARY --within DepthUnit::tick
    python3 scripts/inline-profile.py /tmp/cg.out BINARY --root Math::color

Rows: self instructions (calls to out-of-line functions are not included; give those as
`--root`), the share of the total under the root, the file and line inside the root (or inside
the innermost frame named by `--within`) and the source line. Needs binutils' `addr2line`.
"""

import argparse
import collections
import os
import re
import subprocess
import sys


def costs_by_address(path, binary):
    """Self Ir per instruction address of `binary`'s object in a callgrind file."""
    names = {}
    costs = collections.Counter()
    ob = None
    addr = 0
    after_calls = False
    for line in open(path):
        line = line.rstrip("\n")
        m = re.match(r"(c?ob)=\((\d+)\)(?: (.*))?$", line)
        if m:
            if m.group(3):
                names[m.group(2)] = m.group(3)
            if m.group(1) == "ob":
                ob = m.group(2)
            continue
        if line.startswith("calls="):
            after_calls = True
            continue
        if not line or line[0] not in "+-*0":
            continue
        parts = line.split()
        p = parts[0]
        if p.startswith("0x"):
            addr = int(p, 16)
        elif p.startswith("+"):
            addr += int(p[1:])
        elif p.startswith("-"):
            addr -= int(p[1:])
        elif p != "*":
            continue
        if after_calls:
            # The line after `calls=` carries the call's inclusive cost.
            after_calls = False
            continue
        if len(parts) > 1 and os.path.realpath(names.get(ob, "")) == binary:
            costs[addr] += int(parts[1])
    return costs


def inline_chains(binary, addrs):
    """Innermost-first lists of (function, file:line) per address."""
    text = "\n".join(hex(a) for a in addrs)
    out = subprocess.run(
        ["addr2line", "-i", "-f", "-C", "-a", "-e", binary],
        input=text, capture_output=True, text=True, check=True,
    ).stdout.split("\n")
    chains = {}
    cur = None
    i = 0
    while i < len(out):
        if out[i].startswith("0x"):
            cur = int(out[i], 16)
            chains[cur] = []
            i += 1
        elif cur is not None and i + 1 < len(out):
            chains[cur].append((out[i], out[i + 1]))
            i += 2
        else:
            i += 1
    return chains


def source_line(loc, src):
    file, _, line = loc.rpartition(":")
    line = line.split(" ")[0]
    if not line.isdigit() or not os.path.exists(file):
        return ""
    if src and not file.startswith(src):
        return ""
    with open(file) as f:
        for k, text in enumerate(f, 1):
            if k == int(line):
                return text.strip()[:90]
    return ""


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("callgrind_out")
    ap.add_argument("binary")
    ap.add_argument("--root", default="Device::run_with", help="out-of-line function to break down")
    ap.add_argument("--within", help="group by line inside this inlined function instead")
    ap.add_argument("--top", type=int, default=30)
    args = ap.parse_args()
    binary = os.path.realpath(args.binary)
    costs = costs_by_address(args.callgrind_out, binary)
    chains = inline_chains(binary, sorted(costs))
    agg = collections.Counter()
    for a, c in costs.items():
        chain = chains.get(a, [])
        names = [f for f, _ in chain]
        roots = [k for k, n in enumerate(names) if args.root in n]
        if not roots:
            continue
        k = roots[0]
        if args.within:
            inner = [j for j in range(k) if args.within in names[j]]
            if not inner:
                continue
            k = max(inner)
        agg[chain[k][1]] += c
    total = sum(agg.values())
    print(f"{total:>12,}  instructions under {args.root}" + (f" in {args.within}" if args.within else ""))
    for loc, c in agg.most_common(args.top):
        short = "/".join(loc.split("/")[-2:])
        print(f"{c:>12,} {100 * c / max(total, 1):5.1f}%  {short:32} {source_line(loc, None)}")


if __name__ == "__main__":
    sys.exit(main())
