# One image for every thrustwalk service; docker-compose.yml picks the process per container
# (`thrustwalk service NAME`). The code runs from /app, an editable install: it finds configs/
# (mounted at run time; the copy here is the default) and models/ beside its packages, which a
# site-packages install does not have. .dockerignore keeps local state out of the image.
FROM python:3.11-slim
ENV PYTHONUNBUFFERED=1 PIP_DISABLE_PIP_VERSION_CHECK=1
WORKDIR /app
COPY . .
RUN pip install --no-cache-dir -e . && useradd --create-home thrustwalk
USER thrustwalk
ENTRYPOINT ["thrustwalk"]
