# The blender service: CPU torch, the motion core and database reader, the domain package.
# The database and the checkpoints are mounted (see docker-compose.yml), never baked in.
FROM python:3.11-slim
WORKDIR /app
RUN pip install --no-cache-dir torch==2.13.0 --index-url https://download.pytorch.org/whl/cpu \
 && pip install --no-cache-dir numpy pydantic pydantic-settings fastapi uvicorn httpx typer
COPY pyproject.toml ./
COPY proto proto
COPY motioncore motioncore
COPY motiondb motiondb
COPY services services
COPY storymotion storymotion
ENV STORYMOTION_BLENDER_HOST=0.0.0.0 \
    STORYMOTION_BLENDER_THREADS=2 \
    STORYMOTION_BLENDER_CHECKPOINT_DIR=/data/checkpoints
EXPOSE 8003
CMD ["python", "-m", "uvicorn", "services.blender.app:create_app", "--factory", "--host", "0.0.0.0", "--port", "8003"]
