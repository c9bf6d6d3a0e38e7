#!/usr/bin/env bash
# Set up the web player: three.js from npm into gateway/web/node_modules (served by the gateway
# at /vendor/three/, so the page works offline afterwards), and Debian's chromium for the
# browser tests (tests/web, Playwright with executable_path=/usr/bin/chromium; we never run
# `playwright install`, which downloads a browser build of its own).
#
#   scripts/setup-web.sh             # both
#   scripts/setup-web.sh --no-browser  # only three.js
# Idempotent: skips what is already there. Needs node/npm (apt-get install nodejs npm).
set -euo pipefail
cd "$(dirname "$0")/.."

want_browser=1
[[ "${1:-}" == "--no-browser" ]] && want_browser=0

as_root() { if [[ $(id -u) -eq 0 ]]; then "$@"; elif command -v sudo >/dev/null; then sudo "$@"; else "$@"; fi; }
apt_install() {
  export DEBIAN_FRONTEND=noninteractive
  as_root apt-get update -qq >/dev/null || true
  as_root apt-get install -y -qq "$@" >/dev/null
}

if ! command -v npm >/dev/null; then
  echo "setup-web: npm not found; installing nodejs + npm (Debian)" >&2
  apt_install nodejs npm
fi

three=gateway/web/node_modules/three/build/three.module.js
stamp=gateway/web/node_modules/.package-lock.json
if [[ ! -f "$three" ]] || [[ ! -f "$stamp" ]] || [[ gateway/web/package-lock.json -nt "$stamp" ]]; then
  echo "setup-web: npm ci in gateway/web" >&2
  (cd gateway/web && { npm ci --no-audit --no-fund --loglevel=error || npm install --no-audit --no-fund --loglevel=error; })
fi
test -f "$three" || { echo "setup-web: three.js did not install" >&2; exit 1; }

if [[ $want_browser -eq 1 ]] && [[ ! -x /usr/bin/chromium ]]; then
  echo "setup-web: apt-get install chromium" >&2
  apt_install chromium
fi
echo "setup-web: ok (three $(node -p "require('./gateway/web/node_modules/three/package.json').version" 2>/dev/null || echo '?'), chromium: $([[ -x /usr/bin/chromium ]] && echo yes || echo no))" >&2
