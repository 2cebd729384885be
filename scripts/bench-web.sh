#!/usr/bin/env bash
# The app's frame measured in the browser (tests/web/bench.mjs): the same headless loop as
# `cargo bench --bench app`, run by the release .wasm in Debian's headless chromium.
#
#   scripts/bench-web.sh           (SKIP_WEB_BUILD=1: use the web/dist already built; FRAMES=N)
set -euo pipefail
cd "$(dirname "$0")/.."
if [ "${SKIP_WEB_BUILD:-0}" != "1" ]; then
    scripts/build-web.sh
fi
(cd tests/web && PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1 npm ci --no-audit --no-fund --loglevel=error)
node tests/web/bench.mjs
