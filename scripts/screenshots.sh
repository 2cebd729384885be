#!/usr/bin/env bash
# The README's screenshots: one per view of the app at 1280x800, the controller plane's region
# alone (`--view region`) and one in presentation mode
# (the projector theme, the built-in lesson open), rendered headless by `robust-servo render`
# (egui + the wgpu fill on the machine's adapter; lavapipe where there is no GPU).
# Usage: scripts/screenshots.sh            (writes assets/screenshots/*.png)
set -euo pipefail
cd "$(dirname "$0")/.."
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp/xdg-runtime-$(id -u)}"
mkdir -p "$XDG_RUNTIME_DIR" && chmod 700 "$XDG_RUNTIME_DIR"
cargo build --quiet --bin robust-servo
bin=target/debug/robust-servo
out=assets/screenshots
mkdir -p "$out"
for tab in overview nyquist curves steps family plane; do
  "$bin" render --view app --tab "$tab" --width 1280 --height 800 --out "$out/$tab.png"
done
"$bin" render --view region --width 1280 --height 800 --out "$out/region.png"
"$bin" render --lesson design-cdt --theme projector --presentation --width 1280 --height 800 \
  --out "$out/presentation.png"
