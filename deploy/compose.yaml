# pbd on one machine: the five services and PostgreSQL as the model store.
#   cd deploy && POSTGRES_PASSWORD=... podman-compose up -d     (or docker compose)
# Images: built from deploy/Containerfile (one target per service) and
# deploy/store.Containerfile; `podman-compose build` builds them, or
# deploy/check-containers.sh. Settings from the environment (or a .env file
# beside this one):
#   POSTGRES_PASSWORD  password of the store's pbd role (required)
#   PBD_DDS_DOMAIN     DDS domain of this deployment (default 0)
#   PBD_GATEWAY_PORT   host port of the gateway's HTTP API (default 8080)
#   PBD_TOKEN_FILE     the gateway's bearer-token file on the host (default
#                      ./tokens, lines '<token> <scope>[,<scope>]')
#   PBD_IMAGE_PREFIX   image names' prefix (default localhost/)
#   PBD_BASE_IMAGE     base image of the builds (default the public Debian 12)
# Across several machines see deploy/README.md (unicast DDS peers).
# Health checks are CMD-SHELL strings: podman-compose 1.0 (Debian 12) runs a
# multi-word CMD list as one word.
x-pbd-service: &pbd-service
  restart: on-failure
  environment: &pbd-env
    PBD_DDS_DOMAIN: "${PBD_DDS_DOMAIN:-0}"
    PBD_STORE_URL: "postgresql:host=store port=5432 dbname=pbd user=pbd password=${POSTGRES_PASSWORD} connect_timeout=5"
    PBD_JOBS_DIR: /var/lib/pbd/jobs
    PBD_LOG_FORMAT: text

x-pbd-build: &pbd-build
  context: ..
  dockerfile: deploy/Containerfile
  args:
    BASE: "${PBD_BASE_IMAGE:-docker.io/library/debian:bookworm}"

services:
  store:
    image: "${PBD_IMAGE_PREFIX:-localhost/}pbd-store"
    build:
      context: ..
      dockerfile: deploy/store.Containerfile
      args:
        BASE: "${PBD_BASE_IMAGE:-docker.io/library/debian:bookworm}"
    restart: unless-stopped
    environment:
      POSTGRES_PASSWORD: "${POSTGRES_PASSWORD}"
    volumes:
      - pbd-store:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -q -h 127.0.0.1 -U pbd -d pbd"]
      interval: 5s
      timeout: 5s
      retries: 5
      start_period: 20s

  perception:
    <<: *pbd-service
    image: "${PBD_IMAGE_PREFIX:-localhost/}pbd-perception"
    build: {<<: *pbd-build, target: perception}
    volumes:
      - pbd-jobs:/var/lib/pbd/jobs
    healthcheck: &pbd-health
      test: ["CMD-SHELL", "pbd-perception --health-check"]
      interval: 10s
      timeout: 8s
      retries: 3
      start_period: 60s

  learning:
    <<: *pbd-service
    image: "${PBD_IMAGE_PREFIX:-localhost/}pbd-learning"
    build: {<<: *pbd-build, target: learning}
    depends_on: [store]
    volumes:
      - pbd-jobs:/var/lib/pbd/jobs
    healthcheck:
      <<: *pbd-health
      test: ["CMD-SHELL", "pbd-learning --health-check"]

  motion:
    <<: *pbd-service
    image: "${PBD_IMAGE_PREFIX:-localhost/}pbd-motion"
    build: {<<: *pbd-build, target: motion}
    depends_on: [store]
    healthcheck:
      <<: *pbd-health
      test: ["CMD-SHELL", "pbd-motion --health-check"]

  devices:
    <<: *pbd-service
    image: "${PBD_IMAGE_PREFIX:-localhost/}pbd-devices"
    build: {<<: *pbd-build, target: devices}
    # pbd-devices plays the bundles the gateway unpacked into jobs.dir.
    volumes:
      - pbd-jobs:/var/lib/pbd/jobs:ro
    healthcheck:
      <<: *pbd-health
      test: ["CMD-SHELL", "pbd-devices --health-check"]

  gateway:
    <<: *pbd-service
    image: "${PBD_IMAGE_PREFIX:-localhost/}pbd-gateway"
    build: {<<: *pbd-build, target: gateway}
    depends_on: [store]
    environment:
      <<: *pbd-env
      PBD_GATEWAY_LISTEN_ADDRESS: 0.0.0.0
      PBD_GATEWAY_LISTEN_PORT: "8080"
      PBD_GATEWAY_TOKEN_FILE: /etc/pbd/tokens
    ports:
      - "${PBD_GATEWAY_PORT:-8080}:8080"
    volumes:
      - pbd-jobs:/var/lib/pbd/jobs
      - "${PBD_TOKEN_FILE:-./tokens}:/etc/pbd/tokens:ro"
    healthcheck:
      test: ["CMD-SHELL", "curl -fsS -o /dev/null http://127.0.0.1:8080/v1/health"]
      interval: 10s
      timeout: 5s
      retries: 3
      start_period: 20s

volumes:
  pbd-store:
  pbd-jobs:
