# Forkful server image: build a wheel in one stage, run it as a non-root user in the next.
#   docker compose -f docker/compose.yaml up --build
FROM python:3.11-slim AS build
WORKDIR /src
COPY pyproject.toml README.md ./
COPY forkful ./forkful
RUN pip wheel --no-cache-dir --wheel-dir /wheels .

FROM python:3.11-slim AS runtime
RUN useradd --create-home --uid 10001 forkful \
    && mkdir /data && chown forkful:forkful /data
COPY --from=build /wheels /wheels
RUN pip install --no-cache-dir /wheels/*.whl && rm -rf /wheels
USER forkful
WORKDIR /home/forkful
ENV FORKFUL_DATA_DIR=/data \
    FORKFUL_HOST=0.0.0.0 \
    FORKFUL_PORT=8000 \
    PYTHONUNBUFFERED=1
VOLUME ["/data"]
EXPOSE 8000
HEALTHCHECK --interval=30s --timeout=5s --start-period=40s --retries=3 \
    CMD ["python", "-c", "import sys, urllib.request; sys.exit(0 if urllib.request.urlopen('http://127.0.0.1:8000/api/health', timeout=4).status == 200 else 1)"]
CMD ["forkful", "serve", "--host", "0.0.0.0", "--port", "8000"]
