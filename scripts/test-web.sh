#!/usr/bin/env bash
# The browser tests of the web app, as CI runs them from scripts/check.sh:
#
#   scripts/test-web.sh            (SKIP_WEB_BUILD=1: test the web/dist already built)
#
# 1. Debian's chromium (apt-get, only when /usr/bin/chromium is missing);
# 2. scripts/build-web.sh (the release wasm build into web/dist);
# 3. `npm ci` in tests/web (playwright-core and pngjs, pinned by package-lock.json; no browser
#    download);
# 4. tests/web/browser.test.mjs: serves web/dist on 127.0.0.1 and drives chromium headless
#    (WebGL2 on SwiftShader, no GPU needed).
set -euo pipefail
cd "$(dirname "$0")/.."

stamp() { date -u +%H:%M:%S; }
start=$(date +%s)

if [ ! -x /usr/bin/chromium ]; then
    echo "test-web: installing chromium ($(stamp))"
    SUDO=""
    [ "$(id -u)" -eq 0 ] || SUDO="sudo"
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq chromium
fi

if [ "${SKIP_WEB_BUILD:-0}" != "1" ]; then
    scripts/build-web.sh
fi

echo "test-web: npm ci in tests/web ($(stamp))"
(cd tests/web && PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1 npm ci --no-audit --no-fund --loglevel=error)

echo "test-web: browser tests ($(stamp))"
(cd tests/web && node --test --test-reporter=spec browser.test.mjs)
echo "test-web: passed in $(($(date +%s) - start)) s ($(stamp))"
