# One image for every thrustwalk service; docker-compose.yml picks the process per container
# (`thrustwalk service NAME`). Configs are mounted at run time; the copy here is the default.
FROM python:3.11-slim
ENV PYTHONUNBUFFERED=1 PIP_DISABLE_PIP_VERSION_CHECK=1
WORKDIR /app
COPY . .
RUN pip install --no-cache-dir . && useradd --create-home thrustwalk
USER thrustwalk
ENTRYPOINT ["thrustwalk"]
