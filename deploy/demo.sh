#!/usr/bin/env bash
# The demonstration (./run.sh demo): pbd's main job, whole, on one host.
#   1. start the five services (fresh model store and job folder under <build>/demo),
#   2. submit the bundled pour (Ogawara et al. 6.1: one hand holds the cup while the other
#      pours the bottle into it) through the gateway, following the learning job,
#   3. print the learned task in the style of Ekvall & Kragic's Table I,
#   4. run it in a different scene (data/scenes/pour-new-scene.json: a dish that was not
#      there, the objects rearranged, the cup out of the demonstrated hand's reach) and
#      print the plan with the fallbacks it took,
#   5. print where the job's report is, kill pbd-motion with SIGKILL to show the gateway
#      reporting it down, and stop everything with SIGTERM.
set -euo pipefail
build="${1:-build}"
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/.." && pwd)"
bin="$build/services"
work="$build/demo"
rm -rf "$work"
mkdir -p "$work/jobs" "$work/logs"
work="$(cd "$work" && pwd)"
export CYCLONEDDS_URI="file://$here/dds/cyclonedds-loopback.xml"
export PBD_CONFIG="${PBD_CONFIG:-$here/config/pbd.yaml}"
export PBD_DDS_DOMAIN="${PBD_DDS_DOMAIN:-0}"
port="${PBD_GATEWAY_LISTEN_PORT:-8080}"
export PBD_GATEWAY_LISTEN_PORT="$port"
export PBD_GATEWAY_URL="http://127.0.0.1:$port"
export PBD_STORE_URL="sqlite:$work/models.db"
export PBD_JOBS_DIR="$work/jobs"
export PBD_PERCEPTION_OCTOMAP_PATH="$work/octomap.bt"
# A token for this run only, with both scopes (docs/gateway.md).
export PBD_TOKEN="demo-$(od -An -N16 -tx1 /dev/urandom | tr -d ' \n')"
echo "$PBD_TOKEN read,submit" >"$work/tokens"
export PBD_GATEWAY_TOKEN_FILE="$work/tokens"
logs="$work/logs"

declare -A pids
start() { "$bin/pbd-$1" >"$logs/$1.log" 2>&1 & pids[$1]=$!; }
stop_all() {
  for s in "${!pids[@]}"; do kill -TERM "${pids[$s]}" 2>/dev/null || true; done
  for s in "${!pids[@]}"; do
    if wait "${pids[$s]}" 2>/dev/null; then echo "  pbd-$s stopped cleanly"; else echo "  pbd-$s exited with $?"; fi
  done
  pids=()
}
trap 'stop_all; echo "logs in $logs"' EXIT

# Wait until `pbdctl health` exits with $1 (0 = all ready), at most $2 seconds.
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
if ! wait_for 0 60; then
  echo "services did not all become ready; logs in $logs" >&2
  "$bin/pbdctl" health || true
  exit 1
fi
"$bin/pbdctl" health

echo
echo "== learning: the bundled pour (data/bundles/pour) submitted through the gateway"
"$bin/pbdctl" submit "$root/data/bundles/pour"
job="$("$bin/pbdctl" --json models show pour | sed -n 's/.*"demonstration_id": *"\([^"]*\)".*/\1/p' | head -1)"

echo
echo "== the learned task (model pour, as Table I of Ekvall & Kragic puts it)"
"$bin/pbdctl" models show pour

echo
echo "== performing it in a new scene: data/scenes/pour-new-scene.json"
echo "   (a dish that was not there, the cup and the bottle rearranged, the cup out of the left hand's reach)"
"$bin/pbdctl" task run --model pour --scene "$root/data/scenes/pour-new-scene.json"

echo
echo "== the job's report: $PBD_JOBS_DIR/$job/report.html"
echo "   (served by the gateway at $PBD_GATEWAY_URL/v1/jobs/$job/report/)"

echo
echo "== kill -9 pbd-motion"
kill -KILL "${pids[motion]}"; wait "${pids[motion]}" 2>/dev/null || true; unset 'pids[motion]'
t0=$(date +%s.%N)
wait_for 1 10 || { echo "gateway never reported pbd-motion down" >&2; exit 1; }
t1=$(date +%s.%N)
printf "pbd-motion reported down %.2f s after SIGKILL (gateway.down_after_s = 2.0, heartbeat every 0.5 s)\n" "$(echo "$t1 - $t0" | bc -l)"

echo
echo "== stopping all services (SIGTERM)"
trap - EXIT
stop_all
