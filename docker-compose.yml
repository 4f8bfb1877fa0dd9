# A whole evogait cluster on one Docker host: PostgreSQL for the lineage, a one-shot migration,
# a Ray head, scalable Ray workers and a coordinator that works every queued run.
#
#   docker-compose up -d --scale ray-worker=4
#   docker-compose run --rm coordinator evogait submit /studies/paper.yaml
#   docker-compose run --rm coordinator evogait status
#
# Every service command is a script in deploy/bin, so the same entry points run without Docker.
version: "3.8"

x-evogait: &evogait
  build: .
  image: evogait:latest
  environment:
    EVOGAIT_DATABASE_URL: postgresql+psycopg://evogait:${EVOGAIT_DB_PASSWORD:-evogait}@postgres:5432/evogait
    RAY_HEAD_ADDRESS: ray-head:6380
  volumes:
    - ./studies:/studies:ro
  shm_size: 2gb  # Ray's object store lives in /dev/shm

services:
  postgres:
    image: postgres:16
    environment:
      POSTGRES_USER: evogait
      POSTGRES_PASSWORD: ${EVOGAIT_DB_PASSWORD:-evogait}
      POSTGRES_DB: evogait
    volumes:
      - lineage:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U evogait -d evogait"]
      interval: 5s
      timeout: 5s
      retries: 20

  migrate:
    <<: *evogait
    command: ["migrate"]
    restart: "no"
    depends_on:
      postgres:
        condition: service_healthy

  ray-head:
    <<: *evogait
    command: ["ray-head"]
    environment:
      RAY_PORT: "6380"
      RAY_NUM_CPUS: "0"  # the head schedules; the workers compute
    ports:
      - "8265:8265"  # Ray dashboard and Jobs API (set RAY_DASHBOARD=true to enable)
    healthcheck:
      test: ["CMD", "ray", "status", "--address=ray-head:6380"]
      interval: 5s
      timeout: 10s
      retries: 30

  ray-worker:
    <<: *evogait
    command: ["ray-worker"]
    depends_on:
      ray-head:
        condition: service_healthy

  coordinator:
    <<: *evogait
    command: ["coordinator", "--follow"]
    restart: unless-stopped
    depends_on:
      migrate:
        condition: service_completed_successfully
      ray-head:
        condition: service_healthy

volumes:
  lineage:
