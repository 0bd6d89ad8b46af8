#!/usr/bin/env bash
# The demonstration (./run.sh demo): start the five pbd services on one host,
# show their health through the gateway, kill one with SIGKILL and watch the
# gateway report it down and ready again after a restart, then stop all.
set -euo pipefail
build="${1:-build}"
here="$(cd "$(dirname "$0")" && pwd)"
bin="$build/services"
export CYCLONEDDS_URI="file://$here/dds/cyclonedds-loopback.xml"
export PBD_CONFIG="${PBD_CONFIG:-$here/config/pbd.yaml}"
export PBD_DDS_DOMAIN="${PBD_DDS_DOMAIN:-0}"
port="${PBD_GATEWAY_LISTEN_PORT:-8080}"
export PBD_GATEWAY_LISTEN_PORT="$port"
export PBD_GATEWAY_URL="http://127.0.0.1:$port"
logs="$build/demo-logs"
mkdir -p "$logs"

declare -A pids
start() { "$bin/pbd-$1" >"$logs/$1.log" 2>&1 & pids[$1]=$!; }
stop_all() {
  for s in "${!pids[@]}"; do kill -TERM "${pids[$s]}" 2>/dev/null || true; done
  for s in "${!pids[@]}"; do
    if wait "${pids[$s]}" 2>/dev/null; then echo "  pbd-$s stopped cleanly"; else echo "  pbd-$s exited with $?"; fi
  done
  pids=()
}
trap stop_all EXIT

# Wait until `pbdctl health` says $1 (0 = all ready), at most $2 seconds.
wait_for() {
  local want=$1 limit=$2 t0=$SECONDS
  while true; do
    local rc=0
    "$bin/pbdctl" health >/dev/null 2>&1 || rc=$?
    [ "$rc" -eq "$want" ] && return 0
    [ $((SECONDS - t0)) -ge "$limit" ] && return 1
    sleep 0.1
  done
}

echo "== starting pbd-perception, pbd-learning, pbd-motion, pbd-devices, pbd-gateway (DDS domain $PBD_DDS_DOMAIN, gateway $PBD_GATEWAY_URL)"
for s in perception learning motion devices gateway; do start "$s"; done
if ! wait_for 0 30; then
  echo "services did not all become ready; logs in $logs" >&2
  "$bin/pbdctl" health || true
  exit 1
fi
"$bin/pbdctl" health

echo
echo "== kill -9 pbd-motion"
kill -KILL "${pids[motion]}"; wait "${pids[motion]}" 2>/dev/null || true; unset 'pids[motion]'
t0=$(date +%s.%N)
wait_for 1 10 || { echo "gateway never reported pbd-motion down" >&2; exit 1; }
t1=$(date +%s.%N)
"$bin/pbdctl" health || true
printf "pbd-motion reported down %.2f s after SIGKILL (gateway.down_after_s = 2.0, heartbeat every 0.5 s)\n" "$(echo "$t1 - $t0" | bc -l)"

echo
echo "== restart pbd-motion"
start motion
wait_for 0 30 || { echo "pbd-motion did not come back" >&2; exit 1; }
"$bin/pbdctl" health

echo
echo "== stopping all services (SIGTERM)"
stop_all
trap - EXIT
