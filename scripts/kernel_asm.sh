#!/usr/bin/env bash
# Disassembles one batched evaluation kernel as the `batch_eval` bench links it, counts what its block loop
# does (arithmetic, stores, stack accesses = spills and reloads, calls), and runs llvm-mca on that loop.
#
#   scripts/kernel_asm.sh                      # f32 SH degree 8 at AVX-512
#   scripts/kernel_asm.sh f64 hsh::batch::Hsh8 avx2
#   scripts/kernel_asm.sh f32 sh::batch::Sh8 avx512 3     # the in-body reconstruction of 3 channels
#
# Needs binutils (nm, objdump), perl and llvm-mca (Debian: llvm). Builds into target/asm with v0 symbol mangling,
# which keeps the generic arguments in the symbol names. With LOOP_OUT=FILE the loop's instructions are also
# written to FILE.
set -euo pipefail
T=${1:-f32}
K=${2:-sh::batch::Sh8}
L=${3:-avx512}
C=${4:-}   # empty: the evaluation kernel; 1 or 3: the in-body reconstruction of that many channels
MCPU=${MCPU:-sapphirerapids}
export CARGO_TARGET_DIR=target/asm RUSTFLAGS="-C symbol-mangling-version=v0"
cargo bench -q -p sfr-core --bench batch_eval --no-run 2>/dev/null
BIN=$(ls -t target/asm/release/deps/batch_eval-* | grep -v '\.d$' | head -1)
if [ -z "$C" ]; then
    SYM="sfr_core::batch::eval_${L}::<${T}, sfr_core::generated::${K}>"
else
    SYM="sfr_core::batch::reconstruct::reconstruct_${L}::<${T}, sfr_core::generated::${K}, ${C}>"
fi
read -r ADDR SIZE < <(nm -S -C "$BIN" | awk -v s="$SYM" '{n=$0; sub(/^[^ ]+ [^ ]+ [^ ]+ /, "", n)} n == s {print $1, $2; exit}')
if [ -z "${ADDR:-}" ]; then echo "no symbol $SYM" >&2; exit 1; fi
START=$((16#$ADDR)); END=$((START + 16#$SIZE))
ALL=$(mktemp); LOOP=$(mktemp)
objdump -d --no-show-raw-insn --start-address=$START --stop-address=$END "$BIN" | grep -P '^\s+[0-9a-f]+:\t' > "$ALL"
# the block loop: the instructions under the longest backward jump
perl -ne '
    next unless /^\s+([0-9a-f]+):\t(.*)$/; push @a, hex $1; push @t, $2;
    END {
        my ($f, $e, $best) = (0, 0, 0);
        for my $i (0 .. $#a) {
            next unless $t[$i] =~ /^j\S*\s+([0-9a-f]+)\b/;
            my $to = hex $1;
            if ($to < $a[$i] && $a[$i] - $to > $best) { ($f, $e, $best) = ($to, $a[$i], $a[$i] - $to) }
        }
        for my $i (0 .. $#a) {
            next unless $a[$i] >= $f && $a[$i] < $e;
            my $x = $t[$i]; $x =~ s/#.*//; $x =~ s/<[^>]*>//g;
            print "$x\n" unless $x =~ /^j/;
        }
    }' "$ALL" > "$LOOP"
echo "$SYM: loop of $(wc -l < "$LOOP") instructions"
echo "  fma: $(grep -c 'vf[n]*m[a-z]*[0-9]*p[sd]' "$LOOP" || true)  mul: $(grep -c '^vmulp' "$LOOP" || true)" \
     " add/sub: $(grep -cE '^v(add|sub)p' "$LOOP" || true)  div/sqrt: $(grep -cE '^v(div|sqrt)p' "$LOOP" || true)"
echo "  vector stores: $(grep -cE '^vmov[a-z]* +%[xyz]mm[0-9]+,.*\(' "$LOOP" || true)" \
     " stack accesses (spills, reloads): $(grep -c '(%rsp)' "$LOOP" || true)  calls: $(grep -c '^call' "$LOOP" || true)"
llvm-mca -mcpu="$MCPU" -iterations=100 "$LOOP" 2>/dev/null | sed -n '1,9p'
if [ -n "${LOOP_OUT:-}" ]; then cp "$LOOP" "$LOOP_OUT"; fi
rm -f "$ALL" "$LOOP"
