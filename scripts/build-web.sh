#!/usr/bin/env bash
# Builds the browser app into web/dist, ready to serve statically (scripts/serve-web.sh):
#
#   scripts/build-web.sh
#
# 1. the wasm32 target (rustup) and wasm-bindgen-cli at exactly the version of the wasm-bindgen
#    crate in Cargo.lock, installed by `cargo install` only when the one on PATH differs
#    (cached in ~/.cargo/bin; about a minute on 2 cores the first time);
#    (never through a RUSTC_WORKSPACE_WRAPPER such as scripts/clippy-rustc: that would lint it);
# 2. `cargo build --profile web-release --target wasm32-unknown-unknown` of the app, in its own
#    target directory (target/web, or $WEB_TARGET_DIR) so that it does not wait on the native
#    builds' lock on target/;
# 3. `wasm-bindgen --target web --no-typescript --remove-name-section` into web/dist;
# 4. binaryen's `wasm-opt -Oz`, if available (the issue's "wasm-opt if available"): the .wasm
#    is under the budget without it. WASM_OPT (default `auto`):
#      auto     use `wasm-opt` from PATH when it is binaryen 116 or newer, else skip it;
#      install  `cargo install wasm-opt --version 0.116.1` first when it is missing (crates.io,
#               binaryen built from source: about 12 minutes on 2 cores, cached in ~/.cargo/bin);
#      0        skip it.
#    Debian's binaryen (108) is too old: its output fails in the browser (externref table), so
#    it is not used;
# 5. web/index.html next to them.
#
# Prints the size of the .wasm and fails when it exceeds WASM_MAX_BYTES (6 MB by default).
set -euo pipefail
cd "$(dirname "$0")/.."

PROFILE=web-release
TARGET=wasm32-unknown-unknown
TARGET_DIR="${WEB_TARGET_DIR:-target/web}"
OUT=web/dist
WASM_MAX_BYTES="${WASM_MAX_BYTES:-6000000}"
export CARGO_TERM_COLOR="${CARGO_TERM_COLOR:-never}"

stamp() { date -u +%H:%M:%S; }

rustup target list --installed | grep -qx "$TARGET" || rustup target add "$TARGET"

want=$(awk '/^name = "wasm-bindgen"$/ { getline; gsub(/version = |"/, ""); print; exit }' Cargo.lock)
if [ -z "$want" ]; then
    echo "build-web: no wasm-bindgen in Cargo.lock" >&2
    exit 1
fi
have=$(wasm-bindgen --version 2>/dev/null | awk '{ print $2 }' || true)
if [ "$have" != "$want" ]; then
    echo "build-web: installing wasm-bindgen-cli $want (found: ${have:-none}) ($(stamp))"
    # Without --locked: the CLI's own lock file names versions this registry mirror may lack.
    # --force: cargo's own record of installed crates may name the version while its binary
    # is gone or another (then cargo install would skip it, and the build fail below).
    # Without the default features (rustls for the test runner's downloads, unused here) and
    # built for compile time rather than speed (opt-level 0, no LTO, no debug info): 54 s on 2
    # cores instead of 112 s at opt-level 1 and 6 to 11 minutes at cargo install's release
    # profile; its output is byte for byte the same, and it runs 3.5 s instead of 0.8 s on
    # this app's .wasm (measured 2026-12-17).
    CARGO_PROFILE_RELEASE_OPT_LEVEL=0 CARGO_PROFILE_RELEASE_LTO=false \
        CARGO_PROFILE_RELEASE_CODEGEN_UNITS=16 CARGO_PROFILE_RELEASE_DEBUG=false \
        env -u RUSTC_WORKSPACE_WRAPPER cargo install wasm-bindgen-cli --version "$want" --no-default-features --force
fi

echo "build-web: cargo build --profile $PROFILE --target $TARGET ($(stamp))"
start=$(date +%s)
CARGO_TARGET_DIR="$TARGET_DIR" cargo build --profile "$PROFILE" --target "$TARGET" --bin robust-servo
echo "build-web: cargo build took $(($(date +%s) - start)) s"

wasm="$TARGET_DIR/$TARGET/$PROFILE/robust-servo.wasm"
rm -rf "$OUT"
mkdir -p "$OUT"
wasm-bindgen --target web --no-typescript --remove-name-section --out-dir "$OUT" \
    --out-name robust_servo "$wasm"

WASM_OPT="${WASM_OPT:-auto}"
WASM_OPT_CRATE_VERSION=0.116.1
WASM_OPT_MIN_VERSION=116
wasm_opt_version() { wasm-opt --version 2>/dev/null | awk '{ print $3 }' || true; }
if [ "$WASM_OPT" = "install" ]; then
    v=$(wasm_opt_version)
    if [ -z "$v" ] || [ "$v" -lt "$WASM_OPT_MIN_VERSION" ]; then
        echo "build-web: installing wasm-opt $WASM_OPT_CRATE_VERSION with cargo (found: ${v:-none}) ($(stamp))"
        env -u RUSTC_WORKSPACE_WRAPPER cargo install wasm-opt --version "$WASM_OPT_CRATE_VERSION"
    fi
    WASM_OPT=auto
fi
if [ "$WASM_OPT" = "auto" ]; then
    v=$(wasm_opt_version)
    if [ -n "$v" ] && [ "$v" -ge "$WASM_OPT_MIN_VERSION" ]; then
        echo "build-web: wasm-opt -Oz (binaryen $v) ($(stamp))"
        start=$(date +%s)
        # The features rustc enables for wasm32-unknown-unknown (the module's target_features),
        # and SIMD (.cargo/config.toml).
        wasm-opt -Oz \
            --enable-bulk-memory --enable-nontrapping-float-to-int --enable-sign-ext \
            --enable-mutable-globals --enable-reference-types --enable-multivalue --enable-simd \
            -o "$OUT/robust_servo_bg.opt.wasm" "$OUT/robust_servo_bg.wasm"
        mv "$OUT/robust_servo_bg.opt.wasm" "$OUT/robust_servo_bg.wasm"
        echo "build-web: wasm-opt took $(($(date +%s) - start)) s"
    else
        echo "build-web: no wasm-opt >= $WASM_OPT_MIN_VERSION on PATH (found: ${v:-none}): not used (WASM_OPT=install gets one)"
    fi
elif [ "$WASM_OPT" != "0" ]; then
    echo "build-web: WASM_OPT must be auto, install or 0 (got: $WASM_OPT)" >&2
    exit 1
fi

cp web/index.html "$OUT/"

bytes=$(stat -c %s "$OUT/robust_servo_bg.wasm")
gz=$(gzip -9 -c "$OUT/robust_servo_bg.wasm" | wc -c)
echo "build-web: $OUT/robust_servo_bg.wasm: $bytes bytes ($gz gzipped); site in $OUT ($(stamp))"
if [ "$bytes" -gt "$WASM_MAX_BYTES" ]; then
    echo "build-web: the .wasm is over the budget of $WASM_MAX_BYTES bytes" >&2
    exit 1
fi
