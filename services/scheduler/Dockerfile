# The scheduler service (story + scene -> plan). Build arguments (defaults: what users pull):
# BASE_IMAGE, a Python 3.11 image with python and pip on PATH; PIP_INDEX_URL, the package index.
ARG BASE_IMAGE=python:3.11-slim
FROM ${BASE_IMAGE}
ARG PIP_INDEX_URL=https://pypi.org/simple
# Another address than loopback needs STORYMOTION_SERVICE_TOKEN (runtime/service_auth.py).
ENV PIP_NO_CACHE_DIR=1 PIP_DISABLE_PIP_VERSION_CHECK=1 STORYMOTION_SCHEDULER_HOST=0.0.0.0
WORKDIR /app
RUN pip install --index-url "${PIP_INDEX_URL}" numpy scipy pydantic pydantic-settings fastapi uvicorn httpx typer
COPY . .
EXPOSE 8001
CMD ["python", "-m", "storymotion.cli", "service", "scheduler", "--port", "8001"]
