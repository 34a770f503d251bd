# Two gaswarm replicas on one PostgreSQL, behind nginx: `docker compose -f deploy/compose.yaml up`
# from the repository root, then the API is on http://localhost:8080.
# Change POSTGRES_PASSWORD (and the URLs) before exposing it anywhere.
name: gaswarm

services:
  postgres:
    image: postgres:16
    environment:
      POSTGRES_USER: gaswarm
      POSTGRES_PASSWORD: gaswarm
      POSTGRES_DB: gaswarm
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD", "pg_isready", "-U", "gaswarm", "-d", "gaswarm"]
      interval: 5s
      timeout: 3s
      retries: 10
    restart: unless-stopped

  gaswarm-a:
    build:
      context: ..
      dockerfile: Dockerfile
    image: gaswarm:local
    environment:
      GASWARM_DATABASE_URL: postgres://gaswarm:gaswarm@postgres:5432/gaswarm
      GASWARM_LEASE: 30s
    depends_on:
      postgres:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "/usr/local/bin/gaswarm", "healthcheck"]
      interval: 10s
      timeout: 3s
      retries: 3
      start_period: 5s
    stop_grace_period: 15s
    restart: unless-stopped

  gaswarm-b:
    build:
      context: ..
      dockerfile: Dockerfile
    image: gaswarm:local
    environment:
      GASWARM_DATABASE_URL: postgres://gaswarm:gaswarm@postgres:5432/gaswarm
      GASWARM_LEASE: 30s
    depends_on:
      postgres:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "/usr/local/bin/gaswarm", "healthcheck"]
      interval: 10s
      timeout: 3s
      retries: 3
      start_period: 5s
    stop_grace_period: 15s
    restart: unless-stopped

  proxy:
    image: nginx:1.27-alpine
    ports:
      - "8080:8080"
    volumes:
      - ./nginx.conf:/etc/nginx/conf.d/default.conf:ro
    depends_on:
      gaswarm-a:
        condition: service_healthy
      gaswarm-b:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "wget", "-q", "-O", "/dev/null", "http://127.0.0.1:8080/healthz"]
      interval: 10s
      timeout: 3s
      retries: 3
    restart: unless-stopped

volumes:
  pgdata:
