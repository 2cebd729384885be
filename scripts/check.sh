#!/usr/bin/env bash
# Everything CI runs, in order: system packages, fmt, clippy, the no-default-features build,
# the wasm32 check of the library, and every test (snapshots on lavapipe included).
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

step "cargo clippy --all-targets -D warnings"
cargo clippy --all-targets -- -D warnings

step "library + CLI without the gui feature"
cargo build --no-default-features
cargo clippy --no-default-features --lib --bins -- -D warnings

step "wasm32 check of the library, clippy of the whole browser app"
cargo check --target wasm32-unknown-unknown --no-default-features --lib
# The app's wasm32-only code (src/web/, io::web, the sliced jobs), in its own target dir.
CARGO_TARGET_DIR=target/wasm-check cargo clippy --target wasm32-unknown-unknown --bin robust-servo -- -D warnings

step "tests"
cargo test --all-targets
cargo test --doc

step "web: wasm32 build of the whole app (web/dist) and the browser tests"
scripts/test-web.sh

echo
echo "all checks passed"
