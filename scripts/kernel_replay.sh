#!/usr/bin/env bash
# Replays one batched kernel's block loop outside Rust (4 blocks per call, as the `batch_eval` bench's 64
# directions of 16 lanes) and times it beside variants without its stores, without its arithmetic, with its
# memory constants in a register, and beside independent multiplications of the same count with and without
# the same number of stores. Prints each in ns and cycles per block and as a multiple of its floor
# max(arithmetic / 2, stores), at the clock measured under vector FMAs. See docs/SIMD.md ("Where the time goes").
#
#   scripts/kernel_replay.sh                   # f32 SH degree 8 at AVX-512
#   scripts/kernel_replay.sh f32 sh::batch::Sh10 avx512
#
# Needs what scripts/kernel_asm.sh needs, plus python3 and a C compiler with GNU assembler syntax (cc).
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=target/replay
mkdir -p "$OUT"
LOOP_OUT="$OUT/loop.s" bash scripts/kernel_asm.sh "$@" > /dev/null
python3 scripts/kernel_replay.py "$OUT/loop.s" "$OUT"
cc -O2 -o "$OUT/replay" "$OUT/replay.c" "$OUT/replay.S"
"$OUT/replay"
