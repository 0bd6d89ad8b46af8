#!/bin/sh
# Entrypoint of the pbd-store image (deploy/store.Containerfile): initialises
# $PGDATA on first start (role and database for pbd, password
# authentication from the network), then runs PostgreSQL in the foreground.
# A missing POSTGRES_PASSWORD is one line and exit status 2.
set -eu
if [ -z "${POSTGRES_PASSWORD:-}" ]; then
  echo "pbd-store: environment variable POSTGRES_PASSWORD is not set (the password of the pbd role)" >&2
  exit 2
fi
db="${POSTGRES_DB:-pbd}"
user="${POSTGRES_USER:-pbd}"
if [ ! -s "$PGDATA/PG_VERSION" ]; then
  pwfile="$(mktemp)"
  printf '%s\n' "$POSTGRES_PASSWORD" > "$pwfile"
  initdb -D "$PGDATA" -U postgres --auth-local=peer --auth-host=scram-sha-256 \
         --pwfile="$pwfile" --encoding=UTF8 >/dev/null
  rm -f "$pwfile"
  echo "host all all 0.0.0.0/0 scram-sha-256" >> "$PGDATA/pg_hba.conf"
  echo "host all all ::/0 scram-sha-256" >> "$PGDATA/pg_hba.conf"
  # First start on the local socket only: create the role and the database.
  pg_ctl -D "$PGDATA" -o "-c listen_addresses=''" -w start >/dev/null
  psql -v ON_ERROR_STOP=1 -q -U postgres -d postgres \
       -v user="$user" -v pw="$POSTGRES_PASSWORD" -v db="$db" <<'SQL'
CREATE ROLE :"user" LOGIN PASSWORD :'pw';
CREATE DATABASE :"db" OWNER :"user";
SQL
  pg_ctl -D "$PGDATA" -m fast -w stop >/dev/null
  echo "pbd-store: initialised $PGDATA (database $db, role $user)"
fi
exec postgres -D "$PGDATA" -c listen_addresses='*'
