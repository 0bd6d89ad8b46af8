#!/usr/bin/env bash
# The container check (issue 10): builds the images with podman, brings the
# compose stack (deploy/compose.yaml) up, and from outside the stack, through
# the gateway's published port:
#   1. every container answers its health check and GET /v1/health reports
#      the five services ready;
#   2. the store: pbd-learning opened it (its tables exist in PostgreSQL);
#   3. POST /v1/demonstrations with a bundled demonstration (data/bundles/pour
#      as a tar), follows the job to "succeeded", reads the learned model back;
#   4. restarts the store container and checks that nothing stored was lost
#      (the model reads back the same, the tables hold the same rows);
#   5. bad input: a service container without PBD_STORE_URL, and one whose
#      store does not answer, exit non-zero with one clear line;
# then tears everything down (containers, network, volumes). Steps the
# gateway of this checkout cannot do yet (no POST /v1/demonstrations, no
# bundle) are reported as SKIPPED, and the check fails only on what ran.
#   deploy/check-containers.sh          # log in build/check-containers.log
# Environment: PBD_CHECK_PORT (host port of the gateway, default 18215),
# PBD_CHECK_DOMAIN (DDS domain of the stack, default 215), PBD_CHECK_BUNDLE
# (bundle directory, default data/bundles/pour), PBD_CHECK_KEEP=1 (leave the
# stack up), PBD_CHECK_UNICAST=1 (DDS by unicast peers, compose.unicast.yaml), PBD_PODMAN_HOST_CONF=0 (do not use deploy/podman-host.conf:
# runc and lower ulimits, which this kind of machine needs).
# Needs root or rootful-capable podman, runc, podman-compose, debootstrap
# (installed when missing). Prints the time of every phase and the total.
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
cd "$repo"
port="${PBD_CHECK_PORT:-18215}"
domain="${PBD_CHECK_DOMAIN:-215}"
bundle="${PBD_CHECK_BUNDLE:-$repo/data/bundles/pour}"
project="pbd-check"
work="$(mktemp -d /tmp/pbd-check-containers.XXXXXX)"
mkdir -p "$repo/build"
log="$repo/build/check-containers.log"
: >"$log"

if [ "${PBD_PODMAN_HOST_CONF:-1}" = 1 ]; then export CONTAINERS_CONF="$repo/deploy/podman-host.conf"; fi
need=()
for p in podman podman-compose debootstrap curl; do command -v "$p" >/dev/null || need+=("$p"); done
[ -x /usr/sbin/runc ] || need+=(runc)
if [ ${#need[@]} -gt 0 ]; then
  apt-get update -q >>"$log" && DEBIAN_FRONTEND=noninteractive apt-get install -y -q "${need[@]}" >>"$log"
fi
# Builds and containers yield to everything else on the machine.
slow=(nice -n 19 ionice -c3)

t0=$SECONDS
phase_start=$SECONDS
results=()
failed=0
phase() {  # phase NAME: prints the previous phase's time
  local now=$SECONDS
  [ -n "${phase_name:-}" ] && echo "  ($phase_name: $((now - phase_start)) s)"
  phase_name="$1"; phase_start=$now
  echo "== $1"
}
ok() { results+=("ok      $1"); echo "  ok: $1"; }
bad() { results+=("FAILED  $1"); echo "  FAILED: $1" >&2; failed=1; }
skip() { results+=("SKIPPED $1"); echo "  SKIPPED: $1"; }

token="$(head -c 16 /dev/urandom | od -An -tx1 | tr -d ' \n')"
printf '%s read,submit\n' "$token" >"$work/tokens"
chmod 644 "$work/tokens"
export POSTGRES_PASSWORD
POSTGRES_PASSWORD="$(head -c 12 /dev/urandom | od -An -tx1 | tr -d ' \n')"
export PBD_DDS_DOMAIN="$domain" PBD_GATEWAY_PORT="$port" PBD_TOKEN_FILE="$work/tokens"
export PBD_IMAGE_PREFIX=localhost/ PBD_BASE_IMAGE=localhost/debian:bookworm
compose=(podman-compose -p "$project" -f "$repo/deploy/compose.yaml")
# PBD_CHECK_UNICAST=1: DDS by unicast peers (deploy/compose.unicast.yaml), as across hosts.
if [ "${PBD_CHECK_UNICAST:-0}" = 1 ]; then compose+=(-f "$repo/deploy/compose.unicast.yaml"); fi
api="http://127.0.0.1:$port"
auth=(-H "Authorization: Bearer $token")

teardown() {
  if [ "${PBD_CHECK_KEEP:-0}" = 1 ]; then
    echo "stack left up (PBD_CHECK_KEEP=1): ${compose[*]} down -v"
  else
    "${compose[@]}" down -v >>"$log" 2>&1 || true
    podman volume rm -f "${project}_pbd-store" "${project}_pbd-jobs" >>"$log" 2>&1 || true
  fi
  podman rm -f pbd-check-bad-env pbd-check-bad-store >>"$log" 2>&1 || true
  rm -rf "$work"
}
trap teardown EXIT

phase "base image"
if ! podman image exists localhost/debian:bookworm; then
  rm -rf "$work/rootfs"
  debootstrap --variant=minbase bookworm "$work/rootfs" >>"$log" 2>&1
  tar -C "$work/rootfs" -c . | podman import - localhost/debian:bookworm >>"$log"
  rm -rf "$work/rootfs"
fi
ok "base image localhost/debian:bookworm"

phase "images"
# A host ccache with base_dir=/work (this machine's) makes the build stage's
# compile mostly cache hits; the layers are reused otherwise.
ccache_args=()
host_ccache="${PBD_CHECK_CCACHE:-$HOME/.cache/ccache}"
if [ -d "$host_ccache" ]; then ccache_args=(-v "$host_ccache:/ccache" --build-arg PBD_CCACHE_DIR=/ccache); fi
build_t0=$SECONDS
if ! "${slow[@]}" podman build --build-arg BASE=localhost/debian:bookworm -t localhost/pbd-store \
       -f deploy/store.Containerfile . >>"$log" 2>&1; then
  bad "build pbd-store (see $log)"; exit 1
fi
for s in perception learning motion devices gateway; do
  if ! "${slow[@]}" podman build --build-arg BASE=localhost/debian:bookworm "${ccache_args[@]}" \
         --target "$s" -t "localhost/pbd-$s" -f deploy/Containerfile . >>"$log" 2>&1; then
    bad "build pbd-$s (see $log)"; exit 1
  fi
done
ok "6 images built in $((SECONDS - build_t0)) s"
podman images --format '{{.Repository}} {{.Size}}' | grep -E '^localhost/pbd-(store|perception|learning|motion|devices|gateway) ' \
  | sed 's/^/  /' || true

phase "compose up"
"${compose[@]}" down -v >>"$log" 2>&1 || true
podman volume rm -f "${project}_pbd-store" "${project}_pbd-jobs" >>"$log" 2>&1 || true
if ! "${slow[@]}" "${compose[@]}" up -d >>"$log" 2>&1; then bad "podman-compose up (see $log)"; exit 1; fi
ctr() { echo "${project}_$1_1"; }

# Health: the containers' own checks (compose healthcheck: --health-check over
# DDS, curl /v1/health for the gateway), run now rather than on podman's
# timer (which needs systemd), until all pass or 120 s.
wait_healthy() {
  local deadline=$((SECONDS + ${1:-120})) s all
  while :; do
    all=1
    for s in store perception learning motion devices gateway; do
      if ! podman healthcheck run "$(ctr "$s")" >/dev/null 2>&1; then all=0; fi
    done
    [ $all = 1 ] && return 0
    [ $SECONDS -ge $deadline ] && return 1
    sleep 2
  done
}
health_report() {
  local s
  for s in store perception learning motion devices gateway; do
    local c; c="$(ctr "$s")"
    printf '  %-11s %-28s health: ' "$s" "$(podman inspect -f '{{.State.Status}} (exit {{.State.ExitCode}})' "$c" 2>/dev/null)"
    podman healthcheck run "$c" 2>&1 | tr '\n' ' '
    echo; podman logs --tail 2 "$c" 2>&1 | sed 's/^/      /'
  done
}
phase "health"
if wait_healthy 180; then
  ok "six containers healthy after $((SECONDS - phase_start)) s"
else
  bad "not every container is healthy:"; health_report
fi
h="$(curl -fsS "$api/v1/health" || true)"
if [ -n "$h" ] && python3 -c 'import json,sys; d=json.loads(sys.argv[1]); sys.exit(0 if d["status"]=="ok" and len(d["services"])==5 else 1)' "$h"; then
  ok "GET /v1/health from outside the stack (port $port): status ok, five services"
else
  bad "GET $api/v1/health: ${h:-no answer}"
fi

phase "store"
sql() { podman exec -e PGPASSWORD="$POSTGRES_PASSWORD" "$(ctr store)" psql -h 127.0.0.1 -U pbd -d pbd -Atc "$1"; }
tables="$(sql "select count(*) from information_schema.tables where table_schema='public'" 2>>"$log" || echo 0)"
if [ "${tables:-0}" -gt 0 ]; then
  ok "PostgreSQL holds pbd's $tables tables (created by pbd-learning at start)"
else
  bad "no pbd tables in the store"
fi
rows_before="$(sql "select string_agg(table_name || '=' || (xpath('/row/c/text()', query_to_xml('select count(*) as c from ' || quote_ident(table_name), false, true, '')))[1]::text, ',' order by table_name) from information_schema.tables where table_schema='public'" 2>>"$log" || true)"

phase "demonstration"
model_id=""; model_before=""
code="$(curl -s -o /dev/null -w '%{http_code}' -X POST "${auth[@]}" -H 'Content-Type: application/x-tar' \
        --data-binary '' "$api/v1/demonstrations" || true)"
if [ "$code" = 404 ] || [ "$code" = 405 ] || [ "$code" = 000 ]; then
  skip "POST /v1/demonstrations: this gateway does not serve it (HTTP $code)"
elif [ ! -f "$bundle/manifest.json" ]; then
  skip "POST /v1/demonstrations: no bundle at $bundle"
else
  tar -C "$bundle" -cf "$work/bundle.tar" .
  resp="$(curl -sS -w '\n%{http_code}' -X POST "${auth[@]}" -H 'Content-Type: application/x-tar' \
          --data-binary "@$work/bundle.tar" "$api/v1/demonstrations?rate=0")"
  code="${resp##*$'\n'}"; body="${resp%$'\n'*}"
  if [ "$code" != 202 ]; then
    bad "POST /v1/demonstrations ($(du -h "$work/bundle.tar" | cut -f1)): HTTP $code $body"
  else
    job="$(python3 -c 'import json,sys; print(json.loads(sys.argv[1])["id"])' "$body")"
    ok "POST /v1/demonstrations: job $job accepted"
    deadline=$((SECONDS + 900)); state=""
    while [ $SECONDS -lt $deadline ]; do
      j="$(curl -fsS "${auth[@]}" "$api/v1/jobs/$job" || true)"
      state="$(python3 -c 'import json,sys; print(json.loads(sys.argv[1])["state"])' "$j" 2>/dev/null || true)"
      case "$state" in succeeded|failed) break ;; esac
      sleep 3
    done
    if [ "$state" = succeeded ]; then
      model_id="$(python3 -c 'import json,sys; print(json.loads(sys.argv[1])["model"]["id"])' "$j")"
      ok "job $job succeeded in $((SECONDS - phase_start)) s: model $model_id"
      model_before="$(curl -fsS "${auth[@]}" "$api/v1/models/$model_id" || true)"
      if [ -n "$model_before" ]; then ok "GET /v1/models/$model_id: the learned model ($(echo -n "$model_before" | wc -c) bytes)"
      else bad "GET /v1/models/$model_id read nothing back"; fi
      rows_before="$(sql "select string_agg(table_name || '=' || (xpath('/row/c/text()', query_to_xml('select count(*) as c from ' || quote_ident(table_name), false, true, '')))[1]::text, ',' order by table_name) from information_schema.tables where table_schema='public'" 2>>"$log" || true)"
    else
      bad "job $job ended '$state': $j"
    fi
  fi
fi

phase "restart"
podman restart "$(ctr store)" >>"$log" 2>&1
if wait_healthy 120; then ok "store restarted; six containers healthy again"; else bad "not healthy after the store's restart:"; health_report; fi
rows_after="$(sql "select string_agg(table_name || '=' || (xpath('/row/c/text()', query_to_xml('select count(*) as c from ' || quote_ident(table_name), false, true, '')))[1]::text, ',' order by table_name) from information_schema.tables where table_schema='public'" 2>>"$log" || true)"
if [ -n "$rows_before" ] && [ "$rows_before" = "$rows_after" ]; then
  ok "the store kept every table and row across the restart ($rows_after)"
else
  bad "store rows before the restart '$rows_before', after '$rows_after'"
fi
if [ -n "$model_id" ]; then
  model_after="$(curl -fsS "${auth[@]}" "$api/v1/models/$model_id" || true)"
  if [ -n "$model_after" ] && [ "$model_after" = "$model_before" ]; then ok "GET /v1/models/$model_id reads the same model after the restart"
  else bad "model $model_id after the restart differs or is gone"; fi
else
  skip "model read back after the restart (no model was learned)"
fi

phase "bad input"
net="${project}_default"
out="$("${slow[@]}" podman run --name pbd-check-bad-env --network "$net" -e PBD_DDS_DOMAIN="$domain" \
        localhost/pbd-learning 2>&1)" && rc=0 || rc=$?
if [ $rc -ne 0 ] && [ "$(printf '%s\n' "$out" | wc -l)" -eq 1 ] && [[ "$out" == *PBD_STORE_URL* ]]; then
  ok "learning without PBD_STORE_URL: exit $rc, '$out'"
else
  bad "learning without PBD_STORE_URL: exit $rc, output: $out"
fi
out="$("${slow[@]}" podman run --name pbd-check-bad-store --network "$net" -e PBD_DDS_DOMAIN="$domain" \
        -e PBD_STORE_WAIT_S=3 -e 'PBD_STORE_URL=postgresql:host=nowhere.invalid port=5432 dbname=pbd' \
        localhost/pbd-learning 2>&1)" && rc=0 || rc=$?
if [ $rc -ne 0 ] && [ "$(printf '%s\n' "$out" | wc -l)" -eq 1 ] && [[ "$out" == *nowhere.invalid* ]]; then
  ok "learning with an unreachable store: exit $rc, '$out'"
else
  bad "learning with an unreachable store: exit $rc, output: $out"
fi
podman rm -f pbd-check-bad-env pbd-check-bad-store >>"$log" 2>&1 || true
out="$("${slow[@]}" podman run --rm --network "$net" -e PBD_DDS_DOMAIN="$domain" -e PBD_STORE_WAIT_S=3 \
        -e "PBD_STORE_URL=postgresql:host=store port=5432 dbname=pbd user=pbd password=wrong connect_timeout=5" \
        localhost/pbd-learning 2>&1)" && rc=0 || rc=$?
if [ $rc -ne 0 ] && [ "$(printf '%s\n' "$out" | wc -l)" -eq 1 ] && [[ "$out" == *"model store"* ]]; then
  ok "learning with a wrong store password: exit $rc, '$(echo "$out" | cut -c1-160)...'"
else
  bad "learning with a wrong store password: exit $rc, output: $out"
fi

phase "teardown"
teardown_t0=$SECONDS
trap - EXIT
teardown
left="$(podman ps -a --filter "name=${project}_" --format '{{.Names}}' | wc -l)"
if [ "$left" -eq 0 ]; then ok "stack torn down in $((SECONDS - teardown_t0)) s"; else bad "$left containers left"; fi
echo "  ($phase_name: $((SECONDS - phase_start)) s)"

echo "== summary ($((SECONDS - t0)) s in all; log $log)"
printf '  %s\n' "${results[@]}"
exit $failed
