#!/usr/bin/env bash
# Everything CI runs, in order: system packages, fmt, clippy, the core's dependency tree, the
# CLI without the app, the wasm32 checks, and every test (snapshots on lavapipe included).
# Usage: scripts/check.sh            (the README's test command; .ci/run calls it)
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n=== %s (%s)\n' "$1" "$(date -u +%H:%M:%S)"; }

step "system packages"
scripts/setup.sh

export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp/xdg-runtime-$(id -u)}"
mkdir -p "$XDG_RUNTIME_DIR" && chmod 700 "$XDG_RUNTIME_DIR"
export CARGO_TERM_COLOR=never

step "cargo fmt --check"
cargo fmt --all -- --check

step "cargo clippy --workspace --all-targets -D warnings"
cargo clippy --workspace --all-targets -- -D warnings

step "the layers: no GUI or CLI crate under the core, no CLI crate under the app"
# deps_match PACKAGE PATTERN: prints the crates of PACKAGE's dependency tree named by PATTERN.
deps_match() { cargo tree -p "$1" -e normal,build --prefix none | { grep -E "^($2) v" || true; } | sort -u; }
bad=$(deps_match robust-servo-core 'eframe|egui[a-z_-]*|wgpu[a-z_-]*|winit|rfd|clap[a-z_-]*')
if [ -n "$bad" ]; then echo "robust-servo-core depends on: $bad" >&2; exit 1; fi
bad=$(deps_match robust-servo-app 'clap[a-z_-]*|robust-servo')
if [ -n "$bad" ]; then echo "robust-servo-app depends on: $bad" >&2; exit 1; fi

step "the CLI without the gui feature"
cargo build -p robust-servo --no-default-features
cargo clippy -p robust-servo --no-default-features --lib --bins -- -D warnings

step "wasm32: clippy of the core, the app and the browser binary"
# The core's, the app's wasm32-only code (crates/app/src/web/, io::web, the sliced jobs) and
# the binary's, in a target dir of their own.
CARGO_TARGET_DIR=target/wasm-check cargo clippy --target wasm32-unknown-unknown \
    -p robust-servo-core -p robust-servo-app -p robust-servo --lib --bins -- -D warnings

step "tests"
cargo test --workspace --all-targets
cargo test --workspace --doc

step "web: wasm32 build of the whole app (web/dist) and the browser tests"
scripts/test-web.sh

echo
echo "all checks passed"
