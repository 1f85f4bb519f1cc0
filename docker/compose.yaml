# Forkful as a distributed system on PostgreSQL: a proxy in front of two API replicas,
# two queue workers, the 3D studio in its own process, and the database. Create the
# two secrets first (see docker/README.md), then:
#   docker compose -f docker/compose.yaml up --build
# Scale the API or the workers with e.g. `--scale api=4 --scale worker=3`.

x-forkful: &forkful
  build:
    context: ..
    dockerfile: docker/Dockerfile
  image: forkful:latest
  depends_on:
    db:
      condition: service_healthy
  secrets:
    - admin_token
    - db_password
  volumes:
    - forkful-data:/data
  networks:
    - forkful
  restart: unless-stopped

x-environment: &environment
  FORKFUL_DATABASE_URL: postgresql://forkful@db:5432/forkful
  FORKFUL_DATABASE_PASSWORD_FILE: /run/secrets/db_password
  FORKFUL_ADMIN_TOKEN_FILE: /run/secrets/admin_token
  FORKFUL_PUBLIC_URL: ${FORKFUL_PUBLIC_URL:-http://localhost:8000}
  FORKFUL_JOBS: queue

services:
  db:
    image: postgres:15
    environment:
      POSTGRES_USER: forkful
      POSTGRES_DB: forkful
      POSTGRES_PASSWORD_FILE: /run/secrets/db_password
    command: ["postgres", "-c", "max_connections=200"]
    secrets:
      - db_password
    volumes:
      - pgdata:/var/lib/postgresql/data
    networks:
      - forkful
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U forkful -d forkful"]
      interval: 5s
      timeout: 5s
      retries: 20
    restart: unless-stopped

  # Stateless: any replica answers any request; events reach every replica through
  # PostgreSQL LISTEN/NOTIFY, labels of one session are ordered by row locks.
  api:
    <<: *forkful
    command: ["forkful", "serve", "--host", "0.0.0.0", "--port", "8000", "--viser-port", "0"]
    environment:
      <<: *environment
      FORKFUL_STUDIO_UPSTREAM: ws://studio:8080
      FORKFUL_TRUSTED_PROXIES: '["172.28.0.10"]'
    deploy:
      replicas: 2
    expose:
      - "8000"
    healthcheck:
      test: ["CMD", "python", "-c", "import sys, urllib.request; sys.exit(0 if urllib.request.urlopen('http://127.0.0.1:8000/api/health', timeout=4).status == 200 else 1)"]
      interval: 10s
      timeout: 5s
      start_period: 60s
      retries: 3

  # Safety checks, workspace maps and transfers from the procrastinate queue.
  worker:
    <<: *forkful
    command: ["forkful", "worker", "--heartbeat-file", "/tmp/forkful-worker.alive"]
    environment:
      <<: *environment
    deploy:
      replicas: 2
    healthcheck:  # its loop touches the file every 30 s
      test: ["CMD", "python", "-c", "import os, sys, time; sys.exit(0 if time.time() - os.stat('/tmp/forkful-worker.alive').st_mtime < 90 else 1)"]
      interval: 30s
      timeout: 5s
      start_period: 60s
      retries: 3

  # The viser studio; only the API replicas reach it (they check origins and tokens).
  studio:
    <<: *forkful
    command: ["forkful", "studio", "--viser-host", "0.0.0.0", "--viser-port", "8080"]
    environment:
      <<: *environment
    expose:
      - "8080"
    healthcheck:
      test: ["CMD", "python", "-c", "import socket; socket.create_connection(('127.0.0.1', 8080), 4).close()"]
      interval: 10s
      timeout: 5s
      start_period: 90s
      retries: 3

  # One address for tablets: spreads requests over the replicas, streams SSE and the
  # studio's WebSocket unbuffered.
  proxy:
    image: nginx:1.27-alpine
    volumes:
      - ./nginx.conf:/etc/nginx/conf.d/default.conf:ro
    depends_on:
      api:
        condition: service_healthy
    ports:
      - "8000:8000"
    networks:
      forkful:
        ipv4_address: 172.28.0.10
    healthcheck:
      test: ["CMD", "wget", "-q", "-O", "/dev/null", "http://127.0.0.1:8000/api/health"]
      interval: 10s
      timeout: 5s
      retries: 3
    restart: unless-stopped

networks:
  forkful:
    ipam:
      config:
        - subnet: 172.28.0.0/24

volumes:
  pgdata:
  forkful-data:

secrets:
  admin_token:
    file: ./secrets/admin_token
  db_password:
    file: ./secrets/db_password
