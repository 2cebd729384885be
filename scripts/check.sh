#!/usr/bin/env bash
# Everything CI runs: fmt, clippy on every crate and target (native and wasm32), the layers'
# check, the CLI without the app, every test (snapshots on lavapipe included) and the browser
# tests of the web build.
#
#   scripts/check.sh            (the README's test command; .ci/run calls it)
#
# Each crate is compiled once per target: the native tests' build and the web build go through
# scripts/clippy-rustc, which lints while it compiles, so there is no separate `cargo clippy`
# pass (that would check every dependency again). Two lines of work run side by side on the
# cores' idle time, each with its own target directory:
#
#   background  system packages (scripts/setup.sh), then the web build (scripts/build-web.sh:
#               wasm32, linted) into target/web;
#   foreground  fmt, the layers, the native build of every target (linted), the CLI without
#               `gui`; then, once the background line is done, the tests on quiet cores: the
#               native tests, the doc tests, the browser tests.
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n=== %s (%s)\n' "$1" "$(date -u +%H:%M:%S)"; }
start=$(date +%s)

export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp/xdg-runtime-$(id -u)}"
mkdir -p "$XDG_RUNTIME_DIR" && chmod 700 "$XDG_RUNTIME_DIR"
export CARGO_TERM_COLOR=never
# Clippy's lints, as errors, on the workspace's crates of every build below.
export RUSTC_WORKSPACE_WRAPPER="$PWD/scripts/clippy-rustc"
# The property tests draw the same cases on every run (proptest reads its seed here); another
# draw: PROPTEST_RNG_SEED=N scripts/check.sh. The fuzz target has its own fixed seed.
export PROPTEST_RNG_SEED="${PROPTEST_RNG_SEED:-2002}"

logs=target/check-logs
mkdir -p "$logs"
step "background: system packages, then the wasm32 build (log: $logs/web-build.log)"
(scripts/setup.sh && scripts/build-web.sh) >"$logs/web-build.log" 2>&1 &
background=$!
# Stop the background line too when this script fails or is interrupted.
trap 'kill "$background" 2>/dev/null || true' EXIT

step "cargo fmt --check"
cargo fmt --all -- --check

step "the layers: no GUI or CLI crate under the core, no CLI crate under the app"
# deps_match PACKAGE PATTERN: prints the crates of PACKAGE's dependency tree named by PATTERN.
deps_match() { cargo tree -p "$1" -e normal,build --prefix none | { grep -E "^($2) v" || true; } | sort -u; }
bad=$(deps_match robust-servo-core 'eframe|egui[a-z_-]*|wgpu[a-z_-]*|winit|rfd|clap[a-z_-]*')
if [ -n "$bad" ]; then echo "robust-servo-core depends on: $bad" >&2; exit 1; fi
bad=$(deps_match robust-servo-app 'clap[a-z_-]*|robust-servo')
if [ -n "$bad" ]; then echo "robust-servo-app depends on: $bad" >&2; exit 1; fi

# Every target that has tests or is built by them: the libraries' unit tests, the test
# binaries, the benches (run once each as tests) and the example; not a test harness of
# main.rs, which has no tests (`test = false`; `--all-targets` would build and link one).
TARGETS=(--tests --benches --examples)
step "build and clippy: every crate and target of the workspace"
cargo test --workspace "${TARGETS[@]}" --no-run

# A check, not a build: the GUI crates widen the features of serde, num-traits, bytemuck,
# either and zerocopy, so this variant recompiles them and everything above them (nalgebra, the
# core); type-checking them is what this step is for, and costs a fraction of their codegen.
step "check and clippy: the CLI without the gui feature"
cargo check -p robust-servo --no-default-features

step "waiting for the background line (system packages, wasm32 build)"
if ! wait "$background"; then
    cat "$logs/web-build.log" >&2
    echo "the system packages or the wasm32 build failed (above)" >&2
    exit 1
fi
trap - EXIT
cat "$logs/web-build.log"

step "tests"
cargo test --workspace "${TARGETS[@]}"
cargo test --workspace --doc

# After the native tests, not beside them: chromium paints on the CPU (SwiftShader) and keeps
# about 1.9 cores busy through them (360 CPU-seconds in a 190-second run, measured 2026-12-17).
step "web: the browser tests of the wasm32 build (web/dist)"
SKIP_WEB_BUILD=1 scripts/test-web.sh

echo
echo "all checks passed in $(($(date +%s) - start)) s"
