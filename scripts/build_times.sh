#!/usr/bin/env bash
# Clean release build times (BENCHMARKS.md, "Build"): a downstream crate that evaluates SH through sfr-core with
# only the `sh` feature, the same with every family (sfr-core's defaults), and the whole workspace.
#
#   scripts/build_times.sh [-j JOBS]        (default: every core)
#
# Each build starts from an empty target folder (dependencies come from the local cargo registry, so the
# registry must already hold them: run any cargo build of the workspace once first).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
jobs=()
while getopts "j:" opt; do
    case $opt in
        j) jobs=(-j "$OPTARG") ;;
        *) echo "usage: $0 [-j JOBS]" >&2; exit 2 ;;
    esac
done
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

downstream() {
    local name=$1 features=$2
    local dir="$work/$name"
    mkdir -p "$dir/src"
    cat > "$dir/Cargo.toml" <<TOML
[package]
name = "$name"
version = "0.0.0"
edition = "2024"

[dependencies]
sfr-core = { path = "$root/crates/core", $features }

[workspace]
TOML
    cat > "$dir/src/main.rs" <<'RS'
use sfr_core::{Basis, Family};
fn main() {
    let sh = Basis::new(Family::Sh, 3).expect("degree 3");
    let mut v = vec![0.0; sh.len()];
    sh.eval([0.0, 0.6, 0.8], &mut v).expect("a unit direction");
    println!("{v:?}");
}
RS
    cp "$root/Cargo.lock" "$dir/Cargo.lock"
    local start=$SECONDS
    (cd "$dir" && CARGO_TARGET_DIR="$dir/target" cargo build --release --offline -q "${jobs[@]}")
    echo "$name ($features): $((SECONDS - start)) s"
}

downstream sh-only 'default-features = false, features = ["sh"]'
downstream every-family 'default-features = true'
start=$SECONDS
CARGO_TARGET_DIR="$work/workspace" cargo build --workspace --release --offline -q "${jobs[@]}"
echo "workspace (cargo build --workspace --release): $((SECONDS - start)) s"
