# The blender service: onnxruntime (serving), CPU torch and onnx (exporting a checkpoint to ONNX
# on its first start), the motion core and database reader, the domain package.
# The database and the checkpoints are mounted (see docker-compose.yml), never baked in.
# Build arguments (defaults: what users pull): BASE_IMAGE, a Python 3.11 image with python and
# pip on PATH; PIP_INDEX_URL, the package index; TORCH_INDEX_URL, where the CPU torch wheel is.
# In a network without them: a mirror, or a local wheelhouse (`make containers` does that).
# Three layers (base, packages, sources; .dockerignore keeps the context to the sources).
# websockets: uvicorn serves the WebSocket the gateway streams segments over (/v1/blend/stream).
ARG BASE_IMAGE=python:3.11-slim
FROM ${BASE_IMAGE}
ARG PIP_INDEX_URL=https://pypi.org/simple
ARG TORCH_INDEX_URL=https://download.pytorch.org/whl/cpu
# Another address than loopback needs STORYMOTION_SERVICE_TOKEN (runtime/service_auth.py): the
# service refuses to start without it, and with it every route but the probes requires it.
ENV PIP_NO_CACHE_DIR=1 PIP_DISABLE_PIP_VERSION_CHECK=1 \
    STORYMOTION_BLENDER_HOST=0.0.0.0 \
    STORYMOTION_BLENDER_THREADS=2 \
    STORYMOTION_BLENDER_CHECKPOINT_DIR=/data/checkpoints
WORKDIR /app
RUN pip install torch==2.13.0 --index-url "${TORCH_INDEX_URL}" \
 && pip install --index-url "${PIP_INDEX_URL}" numpy pydantic pydantic-settings fastapi uvicorn websockets httpx typer onnxruntime==1.32.0 onnx==1.23.2
COPY . .
EXPOSE 8003
CMD ["python", "-m", "storymotion.cli", "service", "blender", "--port", "8003"]
