# PostgreSQL as pbd's model store (store.url = postgresql:...), Debian's own
# postgresql on the same base image as the services:
#   podman build -t pbd-store -f deploy/store.Containerfile .
# Environment: POSTGRES_PASSWORD (required: the password of the role pbd),
# POSTGRES_DB / POSTGRES_USER (default pbd / pbd). Data in the volume
# /var/lib/postgresql/data, initialised on first start.
ARG BASE=docker.io/library/debian:bookworm
FROM ${BASE}
RUN apt-get update -q \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends postgresql-15 \
 && rm -rf /var/lib/apt/lists/* \
 && mkdir -p /var/lib/postgresql/data /var/run/postgresql \
 && chown -R postgres:postgres /var/lib/postgresql /var/run/postgresql \
 && chmod 700 /var/lib/postgresql/data
COPY deploy/store-entrypoint.sh /usr/local/bin/pbd-store-entrypoint
ENV PGDATA=/var/lib/postgresql/data PATH=/usr/lib/postgresql/15/bin:$PATH
USER postgres
EXPOSE 5432
STOPSIGNAL SIGINT
ENTRYPOINT ["/usr/local/bin/pbd-store-entrypoint"]
