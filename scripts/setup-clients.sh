#!/usr/bin/env bash
# Real clients used by tests/clients: Debian's Blender (headless BVH import) and three.js from
# npm (BVHLoader under node). Safe to run again; skips what is there.
set -euo pipefail
cd "$(dirname "$0")/.."
if ! command -v blender >/dev/null; then
  if [ "$(id -u)" = 0 ]; then
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends blender
  else
    echo "warning: blender missing; as root: apt-get install -y blender" >&2
  fi
fi
if command -v npm >/dev/null; then
  if [ ! -f tests/clients/node_modules/three/package.json ]; then
    (cd tests/clients && npm ci --no-audit --no-fund --loglevel=error)
  fi
else
  echo "warning: npm missing; as root: apt-get install -y nodejs npm" >&2
fi
