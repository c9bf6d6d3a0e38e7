#!/usr/bin/env bash
# The client generators tests/clients/test_openapi_clients.py runs on the gateway's OpenAPI:
# openapi-python-client (PyPI, pinned here) in its own venv, .cache/openapi-client-venv (it brings
# its own pydantic, ruff, typer, ...: kept out of the project's .venv), and openapi-typescript with
# the TypeScript compiler and the AsyncAPI specification schemas (npm, pinned in
# tests/clients/openapi/package.json and its lock).
# Safe to run again; skips what is there (a stamp per pinned version).
set -euo pipefail
cd "$(dirname "$0")/.."
OPC_VERSION=0.29.1
venv=.cache/openapi-client-venv
if ! "$venv/bin/openapi-python-client" --version 2>/dev/null | grep -qx "openapi-python-client version: $OPC_VERSION"; then
  echo "setup-openapi-clients: openapi-python-client==$OPC_VERSION into $venv" >&2
  mkdir -p .cache
  "${PYTHON:-python3}" -m venv --clear "$venv"  # --clear: a venv whose interpreter moved away is rebuilt whole
  "$venv/bin/pip" install -q "openapi-python-client==$OPC_VERSION"
fi
if command -v npm >/dev/null; then
  dir=tests/clients/openapi
  stamp=$dir/node_modules/.package-lock.json
  if [[ ! -x $dir/node_modules/.bin/openapi-typescript ]] || [[ ! -x $dir/node_modules/.bin/tsc ]] \
     || [[ ! -f $dir/node_modules/@asyncapi/specs/schemas/3.0.0.json ]] \
     || [[ ! -f $stamp ]] || [[ $dir/package-lock.json -nt $stamp ]]; then
    echo "setup-openapi-clients: npm ci in $dir" >&2
    (cd "$dir" && npm ci --no-audit --no-fund --loglevel=error)
  fi
else
  echo "warning: npm missing (openapi-typescript); as root: apt-get install -y nodejs npm" >&2
fi
