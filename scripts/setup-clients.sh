#!/usr/bin/env bash
# Real clients used by tests/clients: Debian's Blender (headless BVH and glTF import; its glTF
# importer needs the system's numpy, python3-numpy), and from npm three.js (BVHLoader,
# GLTFLoader under node) and the Khronos glTF-Validator (gltf-validator); Debian's
# docker-compose, which reads docker-compose.yml in tests/gateway/test_deploy.py. Safe to run
# again; skips what is there.
set -euo pipefail
cd "$(dirname "$0")/.."
need=()
command -v blender >/dev/null || need+=(blender)
/usr/bin/python3 -c 'import numpy' 2>/dev/null || need+=(python3-numpy)
command -v docker-compose >/dev/null || need+=(docker-compose)
if [ ${#need[@]} -gt 0 ]; then
  if [ "$(id -u)" = 0 ]; then
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${need[@]}"
  else
    echo "warning: missing ${need[*]}; as root: apt-get install -y ${need[*]}" >&2
  fi
fi
if command -v npm >/dev/null; then
  if [ ! -f tests/clients/node_modules/three/package.json ] || [ ! -f tests/clients/node_modules/gltf-validator/package.json ]; then
    (cd tests/clients && npm ci --no-audit --no-fund --loglevel=error)
  fi
else
  echo "warning: npm missing; as root: apt-get install -y nodejs npm" >&2
fi
# The OpenAPI client generators (their own venv and npm folder).
bash scripts/setup-openapi-clients.sh
