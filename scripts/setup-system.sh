#!/usr/bin/env bash
# System packages the tests use as real clients and services (Debian): Redis, Blender, Chromium,
# Node.js's npm packages. Safe to run again; skips what is there.
set -euo pipefail
cd "$(dirname "$0")/.."
need=()
command -v redis-server >/dev/null || need+=(redis-server)
command -v blender >/dev/null || need+=(blender)
command -v chromium >/dev/null || need+=(chromium)
command -v node >/dev/null || need+=(nodejs npm)
if [ ${#need[@]} -gt 0 ]; then
  if [ "$(id -u)" = 0 ]; then
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need[@]}"
  else
    echo "warning: missing system packages (${need[*]}); run as root: apt-get install -y ${need[*]}" >&2
  fi
fi
for s in scripts/setup-clients.sh scripts/setup-web.sh; do
  [ -f "$s" ] && bash "$s"
done
exit 0
