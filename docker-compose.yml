# StoryMotion, distributed: Redis (AOF on), the three stages, the gateway and the jobs worker.
#   docker compose up --build            (the motion database must be built first: make db)
#   docker compose up --scale worker=3   (more workers share one Redis)
# Configuration comes from the environment (STORYMOTION_*); the defaults below suit one host.
# The database and the blender's checkpoints are mounted read-only: the services only read
# them (the retrieval artifacts under <db>/retrieval must therefore be built beforehand).

name: storymotion

x-common-env: &common-env
  STORYMOTION_DB_DIR: /data/db
  STORYMOTION_RETRIEVAL_BUILD_IF_MISSING: "false"
  STORYMOTION_REDIS_URL: redis://redis:6379/0

x-db-volume: &db-volume
  type: bind
  source: ${STORYMOTION_DB_HOST_DIR:-./.cache/storymotion/db}
  target: /data/db
  read_only: true

services:
  redis:
    image: redis:7
    command: ["redis-server", "--appendonly", "yes", "--appendfsync", "everysec"]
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
    environment:
      <<: *common-env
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
    environment:
      <<: *common-env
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
    environment:
      <<: *common-env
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
    environment:
      <<: *common-env
      STORYMOTION_GATEWAY_MODE: distributed
      STORYMOTION_GATEWAY_HOST: 0.0.0.0
      # The gateway refuses a non-loopback bind without API keys (issue 7): name=sha256:<hex>, comma-separated.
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
    # The jobs worker (issue 7) is part of the gateway package: same image, another command.
    build:
      context: .
      dockerfile: gateway/Dockerfile
    command: ["storymotion", "worker"]
    environment:
      <<: *common-env
      STORYMOTION_GATEWAY_MODE: embedded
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
      test: ["CMD", "python", "-c", "import redis; redis.Redis.from_url('redis://redis:6379/0').ping()"]
      interval: 10s
      timeout: 3s
      retries: 10
      start_period: 60s
    restart: unless-stopped

volumes:
  redis-data:
