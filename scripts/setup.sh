#!/usr/bin/env bash
# Installs what the tests need on a fresh Debian machine (run as root, or with sudo available):
# lavapipe (software Vulkan) for the wgpu snapshot tests, chromium for the browser tests of the
# web app (scripts/test-web.sh), and the wasm32 target.
set -euo pipefail
need=()
for pkg in mesa-vulkan-drivers libvulkan1 chromium; do
    dpkg -s "$pkg" >/dev/null 2>&1 || need+=("$pkg")
done
if [ ${#need[@]} -gt 0 ]; then
    SUDO=""
    [ "$(id -u)" -eq 0 ] || SUDO="sudo"
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${need[@]}"
fi
rustup target list --installed | grep -q '^wasm32-unknown-unknown$' || rustup target add wasm32-unknown-unknown
