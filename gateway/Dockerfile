# The gateway (public API) and, with `command: storymotion worker`, the jobs worker.
# Build from the repository root: docker build -f gateway/Dockerfile .
FROM python:3.11-slim
WORKDIR /app
# torch first and pinned (the CPU wheel): the project's other dependencies then resolve around it.
RUN pip install --no-cache-dir torch==2.13.0
COPY pyproject.toml ./
COPY proto proto
COPY motioncore motioncore
COPY motiondb motiondb
COPY services services
COPY gateway gateway
COPY storymotion storymotion
COPY bench bench
COPY examples examples
RUN pip install --no-cache-dir .
ENV STORYMOTION_GATEWAY_HOST=0.0.0.0 \
    STORYMOTION_GATEWAY_PORT=8000 \
    STORYMOTION_DB_DIR=/data/db \
    STORYMOTION_SCENES_DIR=/app/examples/scenes
EXPOSE 8000
HEALTHCHECK --interval=10s --timeout=3s --start-period=30s \
  CMD python -c "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/healthz', timeout=2)"
CMD ["storymotion", "service", "gateway", "--mode", "distributed"]
