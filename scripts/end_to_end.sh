#!/usr/bin/env bash
# Wall time of the end-to-end commands that BENCHMARKS.md ("End to end") records, as a Markdown table.
# Usage: scripts/end_to_end.sh [SHARED_DATA_DIR]   (default ../shared/data); builds the release binary first.
set -euo pipefail
cd "$(dirname "$0")/.."
data=${1:-../shared/data}
cargo build --release -q -p sfr-cli
sfr=target/release/sfr
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
run() {
  local name=$1
  shift
  local t0 t1
  t0=$(date +%s.%N)
  "$sfr" "$@" >"$out/stdout" 2>"$out/stderr" || { echo "| $name | failed: $(tail -1 "$out/stderr") |"; return; }
  t1=$(date +%s.%N)
  awk -v n="$name" -v a="$t0" -v b="$t1" 'BEGIN { printf "| %s | %.2f |\n", n, b - a }'
}
echo "| command | seconds |"
echo "|---|---:|"
run "sfr survey (default scene, full)" survey --out "$out/survey"
run "sfr survey --quick" survey --quick --out "$out/quick"
run "sfr fit --max-rmse 0.02 (basic_2.exr matcap, 512x512)" fit --input "$data/matcaps/blender/basic_2.exr" --max-rmse 0.02 --out "$out/mc.json"
run "sfr em --components auto (sunrise.exr, 1024x512, vmf)" em --input "$data/envmaps/blender/sunrise.exr" --lobe vmf --components auto --out "$out/a.json"
run "sfr em --components auto (sunset.exr, 512x256, vmf)" em --input "$data/envmaps/polyhaven-512/sunset.exr" --lobe vmf --components auto --out "$out/b.json"
