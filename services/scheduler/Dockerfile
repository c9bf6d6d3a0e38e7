FROM python:3.11-slim
WORKDIR /app
COPY pyproject.toml ./
COPY proto proto
COPY motioncore motioncore
COPY motiondb motiondb
COPY services services
COPY storymotion storymotion
RUN pip install --no-cache-dir numpy scipy pydantic pydantic-settings fastapi uvicorn httpx typer
ENV STORYMOTION_SCHEDULER_HOST=0.0.0.0
EXPOSE 8001
CMD ["python", "-m", "uvicorn", "services.scheduler.app:create_app", "--factory", "--host", "0.0.0.0", "--port", "8001"]
