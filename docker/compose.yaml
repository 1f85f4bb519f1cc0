# Forkful with PostgreSQL. Create the two secrets first (see docker/README.md), then:
#   docker compose -f docker/compose.yaml up --build
services:
  db:
    image: postgres:15
    environment:
      POSTGRES_USER: forkful
      POSTGRES_DB: forkful
      POSTGRES_PASSWORD_FILE: /run/secrets/db_password
    secrets:
      - db_password
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U forkful -d forkful"]
      interval: 5s
      timeout: 5s
      retries: 20
    restart: unless-stopped

  forkful:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: forkful:latest
    command: ["forkful", "serve", "--host", "0.0.0.0", "--port", "8000"]
    depends_on:
      db:
        condition: service_healthy
    environment:
      FORKFUL_DATABASE_URL: postgresql://forkful@db:5432/forkful
      FORKFUL_DATABASE_PASSWORD_FILE: /run/secrets/db_password
      FORKFUL_ADMIN_TOKEN_FILE: /run/secrets/admin_token
      FORKFUL_PUBLIC_URL: ${FORKFUL_PUBLIC_URL:-http://localhost:8000}
    secrets:
      - admin_token
      - db_password
    volumes:
      - forkful-data:/data
    ports:
      - "8000:8000"
    restart: unless-stopped

volumes:
  pgdata:
  forkful-data:

secrets:
  admin_token:
    file: ./secrets/admin_token
  db_password:
    file: ./secrets/db_password
