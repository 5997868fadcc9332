#!/usr/bin/env bash
# Runs the cargo-fuzz targets of fuzz/ one after another, one process each (libFuzzer's -jobs=1 default), for
# a time or a number of runs per target, and prints each target's executions and crashes.
#
#   scripts/fuzz.sh [-t SECONDS | -n RUNS] [TARGET...]      (default: -t 60, every target)
#
# Needs cargo-fuzz (`cargo install cargo-fuzz`) and a C++ compiler for libFuzzer; on a stable toolchain it sets
# RUSTC_BOOTSTRAP=1 for cargo-fuzz's -Z flags. Each target's corpus grows in fuzz/work/corpus/TARGET (not
# committed): the committed seeds of fuzz/corpus/TARGET, plus the real maps of ../shared/data where that folder
# exists (EXR and HDR files). Crashes go to fuzz/work/artifacts/TARGET/; replay one with
#   RUSTC_BOOTSTRAP=1 cargo fuzz run -s none TARGET fuzz/work/artifacts/TARGET/crash-...
# Environment: SANITIZER (default none: debug assertions and libFuzzer's limits, about 2x the executions of
# address; set SANITIZER=address for ASan), CARGO_TARGET_DIR (default fuzz/target).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
shared="$root/../shared/data"
all=(decode_exr decode_hdr decode_png csv basis_model_json mixture_json parse_direction)
limit=(-max_total_time=60)
while getopts "t:n:" opt; do
    case $opt in
        t) limit=(-max_total_time="$OPTARG") ;;
        n) limit=(-runs="$OPTARG") ;;
        *) echo "usage: $0 [-t SECONDS | -n RUNS] [TARGET...]" >&2; exit 2 ;;
    esac
done
shift $((OPTIND - 1))
targets=("$@")
[ ${#targets[@]} -eq 0 ] && targets=("${all[@]}")
export RUSTC_BOOTSTRAP=1
sanitizer=${SANITIZER:-none}
work="$root/fuzz/work"
cd fuzz
if [ ${#targets[@]} -eq ${#all[@]} ]; then
    cargo fuzz build -s "$sanitizer"
else
    for t in "${targets[@]}"; do cargo fuzz build -s "$sanitizer" "$t"; done
fi
summary=()
for t in "${targets[@]}"; do
    corpus="$work/corpus/$t"
    artifacts="$work/artifacts/$t"
    mkdir -p "$corpus" "$artifacts"
    cp -n corpus/"$t"/* "$corpus"/
    case $t in
        decode_exr) pattern='*.exr' ;;
        decode_hdr) pattern='*.hdr' ;;
        *) pattern='' ;;
    esac
    if [ -n "$pattern" ] && [ -d "$shared" ]; then
        find "$shared" -name "$pattern" -exec cp -n {} "$corpus"/ \;
    fi
    # inputs up to 64 KiB for the decoders (real maps are read truncated), 4 KiB for the text readers
    case $t in decode_*) max_len=65536 ;; *) max_len=4096 ;; esac
    log="$work/$t.log"
    set +e
    cargo fuzz run -s "$sanitizer" "$t" "$corpus" -- "${limit[@]}" -max_len=$max_len \
        -rss_limit_mb=2048 -malloc_limit_mb=1024 -timeout=10 -print_final_stats=1 \
        -artifact_prefix="$artifacts/" 2>&1 | tee "$log" | grep -E "^#[0-9]+.*(pulse|DONE)|ERROR|panicked"
    status=${PIPESTATUS[0]}
    set -e
    runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' | tail -1)
    crashes=$(find "$artifacts" -type f | wc -l)
    summary+=("$t: ${runs:-?} executions, exit $status, $crashes artifact(s) in fuzz/work/artifacts/$t")
done
printf '%s\n' "${summary[@]}"
