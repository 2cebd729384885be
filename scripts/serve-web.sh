#!/usr/bin/env bash
# Serves the built site (scripts/build-web.sh) on http://127.0.0.1:PORT/ (default 8080):
#
#   scripts/serve-web.sh [PORT]
#
# localhost counts as a secure context, so browsers with WebGPU use it; others get WebGL2.
set -euo pipefail
cd "$(dirname "$0")/.."
PORT="${1:-8080}"
if [ ! -f web/dist/index.html ]; then
    echo "serve-web: web/dist is not built; run scripts/build-web.sh first" >&2
    exit 1
fi
echo "serve-web: http://127.0.0.1:$PORT/ (Ctrl-C to stop)"
exec python3 -m http.server --bind 127.0.0.1 "$PORT" --directory web/dist
