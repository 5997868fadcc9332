#!/usr/bin/env bash
# Times synthetic AVX-512 loops of 185 independent operations (additions, multiplications, FMAs, with register
# or embedded-broadcast operands) with 0, 40 and 81 64-byte stores among them, and an integer latency chain
# as a clock check: what the stores cost the arithmetic on this core (docs/SIMD.md, "Where the time goes").
#
#   scripts/store_probe.sh
#
# Needs python3 and a C compiler with GNU assembler syntax (cc); the CPU must have AVX-512F.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=target/store_probe
mkdir -p "$OUT"
python3 scripts/store_probe.py "$OUT"
cc -O2 -o "$OUT/probe" "$OUT/probe.c" "$OUT/probe.S"
"$OUT/probe"
