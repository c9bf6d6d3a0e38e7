#!/usr/bin/env bash
# `make containers`: the real containers, end to end. Builds every image of docker-compose.yml,
# starts the stack with Debian's docker-compose, sends a generation through the containerised
# gateway, kills the blender container (the gateway must answer 503 naming the blender), starts
# it again (the gateway must recover), then stops the stack. Prints one JSON summary (timings,
# image sizes) on stdout and keeps it in $WORK/summary.json.
#
# For machines without an image registry or PyPI's CDN (the development machines): as root it
# starts Debian's dockerd when none answers (vfs storage, no iptables, no default bridge), makes
# the base image with debootstrap + docker import (Debian bookworm's Python 3.11 in a venv at
# /usr/local, like python:3.11-slim), builds a Redis image on it, and serves a local wheelhouse
# (scripts/containers/wheelhouse.py) as the package index; builds use the host's network.
# Elsewhere set STORYMOTION_BASE_IMAGE / _REDIS_IMAGE / _PIP_INDEX_URL yourself, or use
# `docker compose up --build` with the defaults. Needs the motion database (make db) with its
# retrieval artifacts (built the first time retrieval starts; make test / make demo do that).
#   KEEP=1 make containers     leave the stack running afterwards
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
WORK=${STORYMOTION_CONTAINERS_WORK:-/var/tmp/storymotion-containers}
PY=${PY:-$ROOT/.venv/bin/python}
DOCKER=$(command -v /usr/bin/docker || command -v docker)
COMPOSE=${COMPOSE:-docker-compose}
export COMPOSE_PROJECT_NAME=${COMPOSE_PROJECT_NAME:-storymotion-check}
mkdir -p "$WORK"
t0=$SECONDS
log() { echo "containers: $*" >&2; }
lap() { echo $((SECONDS - t0)); }

# --- the engine -----------------------------------------------------------------------------
if ! "$DOCKER" info >/dev/null 2>&1; then
  command -v dockerd >/dev/null && [ "$(id -u)" = 0 ] || { log "no Docker engine answers, and none can be started here (root and dockerd: apt-get install docker.io)"; exit 2; }
  log "starting dockerd (vfs storage, no iptables, no default bridge); log $WORK/dockerd.log"
  nohup dockerd --storage-driver=vfs --iptables=false --bridge=none >"$WORK/dockerd.log" 2>&1 &
  for _ in $(seq 1 60); do "$DOCKER" info >/dev/null 2>&1 && break; sleep 1; done
  "$DOCKER" info >/dev/null 2>&1 || { log "dockerd did not start: $(tail -n 5 "$WORK/dockerd.log")"; exit 2; }
fi

# --- images that cannot be pulled here --------------------------------------------------------
if [ -z "${STORYMOTION_BASE_IMAGE:-}" ]; then
  export STORYMOTION_BASE_IMAGE=storymotion/debian-python:bookworm
  if ! "$DOCKER" image inspect "$STORYMOTION_BASE_IMAGE" >/dev/null 2>&1; then
    command -v debootstrap >/dev/null || { log "no base image and no debootstrap (apt-get install debootstrap)"; exit 2; }
    log "making $STORYMOTION_BASE_IMAGE with debootstrap (Debian bookworm, python3 in a venv at /usr/local)"
    rm -rf "$WORK/rootfs"
    debootstrap --variant=minbase --include=python3,python3-venv,ca-certificates bookworm "$WORK/rootfs" \
      "${STORYMOTION_DEBIAN_MIRROR:-http://deb.debian.org/debian}" >"$WORK/debootstrap.log" 2>&1
    chroot "$WORK/rootfs" python3 -m venv /usr/local
    tar --numeric-owner -C "$WORK/rootfs" -c . | "$DOCKER" import \
      --change 'ENV PATH=/usr/local/bin:/usr/local/sbin:/usr/sbin:/usr/bin:/sbin:/bin' --change 'ENV LANG=C.UTF-8' \
      --change 'CMD ["python3"]' - "$STORYMOTION_BASE_IMAGE" >/dev/null
    rm -rf "$WORK/rootfs"
  fi
fi
base_s=$(lap)
if [ -z "${STORYMOTION_REDIS_IMAGE:-}" ]; then
  export STORYMOTION_REDIS_IMAGE=storymotion/redis:bookworm
  "$DOCKER" image inspect "$STORYMOTION_REDIS_IMAGE" >/dev/null 2>&1 || \
    "$DOCKER" build -q --network host --build-arg BASE_IMAGE="$STORYMOTION_BASE_IMAGE" -t "$STORYMOTION_REDIS_IMAGE" \
      -f scripts/containers/redis.Dockerfile scripts/containers >/dev/null
fi

# --- the package index ------------------------------------------------------------------------
server_pid=""
cleanup() {
  [ -n "$server_pid" ] && kill "$server_pid" 2>/dev/null || true
  if [ "${KEEP:-0}" != 1 ]; then $COMPOSE down -v --remove-orphans >/dev/null 2>&1 || true; fi
}
trap cleanup EXIT
if [ -z "${STORYMOTION_PIP_INDEX_URL:-}" ]; then
  "$PY" scripts/containers/wheelhouse.py "$WORK/wheels"
  port=$("$PY" -c "from runtime.localnet import free_port; print(free_port(8700))")
  "$PY" -m http.server "$port" --bind 127.0.0.1 --directory "$WORK/wheels" >"$WORK/index.log" 2>&1 &
  server_pid=$!
  export STORYMOTION_PIP_INDEX_URL=http://127.0.0.1:$port/simple STORYMOTION_TORCH_INDEX_URL=http://127.0.0.1:$port/simple
  export STORYMOTION_BUILD_NETWORK=host
fi
index_s=$(lap)

# --- secrets and ports for this run -----------------------------------------------------------
key=$("$PY" -c "import secrets; print('sm_' + secrets.token_hex(20))")
export STORYMOTION_API_KEYS="check=sha256:$("$PY" -c "import hashlib,sys; print(hashlib.sha256(sys.argv[1].encode()).hexdigest())" "$key")"
export STORYMOTION_SERVICE_TOKEN=$("$PY" -c "import secrets; print(secrets.token_hex(24))")
export STORYMOTION_GATEWAY_PORT=$("$PY" -c "from runtime.localnet import free_port; print(free_port(8800))")
export STORYMOTION_DB_HOST_DIR=${STORYMOTION_DB_HOST_DIR:-$ROOT/.cache/storymotion/db}
[ -f "$STORYMOTION_DB_HOST_DIR/retrieval/manifest.json" ] || { log "no retrieval artifacts in $STORYMOTION_DB_HOST_DIR (make db, then one storymotion generate)"; exit 2; }

# --- build, start, check ----------------------------------------------------------------------
log "building the images (base $STORYMOTION_BASE_IMAGE, index $STORYMOTION_PIP_INDEX_URL)"
$COMPOSE build >"$WORK/build.log" 2>&1 || { tail -n 30 "$WORK/build.log" >&2; exit 1; }
build_s=$(lap)
log "starting the stack (gateway on 127.0.0.1:$STORYMOTION_GATEWAY_PORT)"
$COMPOSE up -d >"$WORK/up.log" 2>&1 || { tail -n 30 "$WORK/up.log" >&2; $COMPOSE logs --tail 30 >&2; exit 1; }
up_s=$(lap)  # `up -d` returns once every dependency is healthy (depends_on: service_healthy)
disk=$(du -sh "$("$DOCKER" info --format '{{.DockerRootDir}}')" 2>/dev/null | cut -f1 || echo "?")
"$PY" scripts/containers/check.py "http://127.0.0.1:$STORYMOTION_GATEWAY_PORT" "$key" --compose "$COMPOSE" \
  --times "base_s=$base_s,index_s=$index_s,build_s=$build_s,up_s=$up_s" --disk "$disk" --out "$WORK/summary.json" \
  || { $COMPOSE ps >&2; $COMPOSE logs --tail 40 >&2; exit 1; }
