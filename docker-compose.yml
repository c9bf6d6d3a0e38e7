# StoryMotion, distributed: Redis (AOF on), the three stages, the gateway and the jobs worker.
#   docker compose up --build            (the motion database must be built first: make db)
#   docker compose up --scale worker=3   (more workers share one Redis)
# Configuration comes from the environment (STORYMOTION_*); the defaults below suit one host.
# The database and the blender's checkpoints are mounted read-only: the services only read
# them (the retrieval artifacts under <db>/retrieval must therefore be built beforehand).
# No top-level `name:` so that Debian's docker-compose 1.29 reads the file too (project name =
# folder name, or COMPOSE_PROJECT_NAME).
# Stages bind 0.0.0.0 inside their containers, so they need the shared STORYMOTION_SERVICE_TOKEN
# (runtime/service_auth.py): set it (24+ characters) with STORYMOTION_API_KEYS.
# Images: the defaults pull python:3.11-slim and redis:7 and install from PyPI (torch from
# PyTorch's CPU index); STORYMOTION_BASE_IMAGE, STORYMOTION_REDIS_IMAGE, STORYMOTION_PIP_INDEX_URL,
# STORYMOTION_TORCH_INDEX_URL and STORYMOTION_BUILD_NETWORK change them (`make containers` builds
# everything from a debootstrap base and a local wheelhouse, for machines without registries).

x-build-args: &build-args
  BASE_IMAGE: ${STORYMOTION_BASE_IMAGE:-python:3.11-slim}
  PIP_INDEX_URL: ${STORYMOTION_PIP_INDEX_URL:-https://pypi.org/simple}
  TORCH_INDEX_URL: ${STORYMOTION_TORCH_INDEX_URL:-https://download.pytorch.org/whl/cpu}

x-stage-env: &stage-env
  STORYMOTION_DB_DIR: /data/db
  STORYMOTION_RETRIEVAL_BUILD_IF_MISSING: "false"
  STORYMOTION_REDIS_URL: redis://redis:6379/0
  STORYMOTION_SERVICE_TOKEN: ${STORYMOTION_SERVICE_TOKEN:?set STORYMOTION_SERVICE_TOKEN (24+ characters, shared by the stages and the gateway)}

x-db-volume: &db-volume
  type: bind
  source: ${STORYMOTION_DB_HOST_DIR:-./.cache/storymotion/db}
  target: /data/db
  read_only: true

services:
  redis:
    image: ${STORYMOTION_REDIS_IMAGE:-redis:7}
    # fsync on every write: a job the gateway accepted (202) survives a Redis crash.
    # Reached only on the compose network (no published port): protected mode off, as the
    # official image's entrypoint does, so that Debian's redis-server takes the same command.
    command: ["redis-server", "--appendonly", "yes", "--appendfsync", "always", "--dir", "/data",
              "--protected-mode", "no"]
    volumes:
      - redis-data:/data
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
      timeout: 3s
      retries: 10
    restart: unless-stopped

  scheduler:
    build:
      context: .
      dockerfile: services/scheduler/Dockerfile
      args: *build-args
      network: ${STORYMOTION_BUILD_NETWORK:-default}
    image: storymotion/scheduler:latest
    environment:
      <<: *stage-env
      STORYMOTION_SCHEDULER_HOST: 0.0.0.0
      STORYMOTION_SCHEDULER_PORT: "8001"
      STORYMOTION_LLM_URL: ${STORYMOTION_LLM_URL:-}
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8001/readyz', timeout=2)"]
      interval: 10s
      timeout: 3s
      retries: 12
      start_period: 10s
    restart: unless-stopped

  retrieval:
    build:
      context: .
      dockerfile: services/retrieval/Dockerfile
      args: *build-args
      network: ${STORYMOTION_BUILD_NETWORK:-default}
    image: storymotion/retrieval:latest
    environment:
      <<: *stage-env
      STORYMOTION_RETRIEVAL_HOST: 0.0.0.0
      STORYMOTION_RETRIEVAL_PORT: "8002"
    volumes:
      - *db-volume
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8002/readyz', timeout=2)"]
      interval: 10s
      timeout: 3s
      retries: 30
      start_period: 60s
    restart: unless-stopped

  blender:
    build:
      context: .
      dockerfile: services/blender/Dockerfile
      args: *build-args
      network: ${STORYMOTION_BUILD_NETWORK:-default}
    image: storymotion/blender:latest
    environment:
      <<: *stage-env
      STORYMOTION_BLENDER_HOST: 0.0.0.0
      STORYMOTION_BLENDER_PORT: "8003"
      STORYMOTION_BLENDER_CHECKPOINT_DIR: /data/checkpoints
    volumes:
      - *db-volume
      - type: bind
        source: ./services/blender/checkpoints
        target: /data/checkpoints
        read_only: true
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8003/readyz', timeout=2)"]
      interval: 10s
      timeout: 3s
      retries: 30
      start_period: 30s
    restart: unless-stopped

  gateway:
    build:
      context: .
      dockerfile: gateway/Dockerfile
      args: *build-args
      network: ${STORYMOTION_BUILD_NETWORK:-default}
    image: storymotion/gateway:latest
    environment:
      <<: *stage-env
      STORYMOTION_GATEWAY_MODE: distributed
      STORYMOTION_GATEWAY_HOST: 0.0.0.0
      # The gateway refuses a non-loopback bind without API keys: name=sha256:<hex>, comma-separated.
      STORYMOTION_API_KEYS: ${STORYMOTION_API_KEYS:?set STORYMOTION_API_KEYS (name=sha256:<hex>) to serve the gateway}
      STORYMOTION_GATEWAY_PORT: "8000"
      STORYMOTION_SCHEDULER_URL: http://scheduler:8001
      STORYMOTION_RETRIEVAL_URL: http://retrieval:8002
      STORYMOTION_BLENDER_URL: http://blender:8003
    ports:
      - "${STORYMOTION_GATEWAY_PORT:-8000}:8000"
    volumes:
      - *db-volume
    depends_on:
      redis:
        condition: service_healthy
      scheduler:
        condition: service_healthy
      retrieval:
        condition: service_healthy
      blender:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/readyz', timeout=2)"]
      interval: 10s
      timeout: 3s
      retries: 12
      start_period: 20s
    restart: unless-stopped

  worker:
    # The jobs worker is part of the gateway package: the gateway's image, another command.
    build:
      context: .
      dockerfile: gateway/Dockerfile
      args: *build-args
      network: ${STORYMOTION_BUILD_NETWORK:-default}
    image: storymotion/gateway:latest
    command: ["storymotion", "worker"]
    # `docker compose up --scale worker=N`: no fixed name or port, every replica reads the one
    # Redis queue; SIGTERM puts a running job back on the queue at once (arq), so 30 s is plenty.
    stop_grace_period: 30s
    environment:
      <<: *stage-env
      STORYMOTION_GATEWAY_MODE: embedded
      # arq re-runs a killed worker's job after job timeout + 10 s (README, "Batch jobs").
      STORYMOTION_JOB_TIMEOUT_S: ${STORYMOTION_JOB_TIMEOUT_S:-120}
      # Rewritten every 5 s once the models are loaded and Redis answers (the health check below).
      STORYMOTION_WORKER_HEALTH_FILE: /tmp/storymotion-worker.alive
      STORYMOTION_BLENDER_CHECKPOINT_DIR: /data/checkpoints
    volumes:
      - *db-volume
      - type: bind
        source: ./services/blender/checkpoints
        target: /data/checkpoints
        read_only: true
    depends_on:
      redis:
        condition: service_healthy
    healthcheck:
      # ready = models loaded and the heartbeat fresh (not just "Redis answers")
      test: ["CMD", "python", "-c", "import os, sys, time; sys.exit(time.time() - os.path.getmtime('/tmp/storymotion-worker.alive') > 20)"]
      interval: 10s
      timeout: 3s
      retries: 10
      start_period: 60s
    restart: unless-stopped

volumes:
  redis-data:
