#!/bin/bash
# Entrypoint of pbd's service images (deploy/Containerfile). Before it runs
# pbd-$PBD_SERVICE with the container's arguments it refuses to start, with
# one line on stderr and a non-zero status, when
#   - an environment variable the deployment must set (PBD_REQUIRED_ENV, set
#     per image) is missing or empty: status 2;
#   - the store is PostgreSQL (PBD_STORE_URL=postgresql:...) and its host
#     does not accept connections within PBD_STORE_WAIT_S seconds (default
#     30; the store container may start at the same time): status 4.
# Every other startup failure (bad config, the store refusing the login, DDS)
# is the service's own one line and exit status (docs/configuration.md).
set -euo pipefail
prog="pbd-${PBD_SERVICE:?PBD_SERVICE is not set in this image}"
case "${1:-}" in
  --health-check|--version|--help|-h|--print-config) exec "/usr/local/bin/$prog" "$@" ;;
esac
for var in ${PBD_REQUIRED_ENV:-}; do
  if [ -z "${!var:-}" ]; then
    echo "$prog: environment variable $var is not set (see deploy/README.md)" >&2
    exit 2
  fi
done

# host and port of a libpq connection string: key=value words or a URI.
store_endpoint() {
  local conn="$1" host="" port="5432" w
  if [[ "$conn" =~ ^postgres(ql)?:// ]]; then
    local rest="${conn#*://}"
    rest="${rest%%/*}"; rest="${rest%%\?*}"; rest="${rest##*@}"
    host="${rest%%:*}"
    [[ "$rest" == *:* ]] && port="${rest##*:}"
  else
    for w in $conn; do
      case "$w" in host=*) host="${w#host=}" ;; hostaddr=*) host="${w#hostaddr=}" ;; port=*) port="${w#port=}" ;; esac
    done
  fi
  echo "${host:-localhost} $port"
}
if [[ "${PBD_STORE_URL:-}" == postgresql:* ]]; then
  read -r host port < <(store_endpoint "${PBD_STORE_URL#postgresql:}")
  if [[ "$host" != /* ]]; then  # a socket directory needs no network
    wait_s="${PBD_STORE_WAIT_S:-30}"
    deadline=$(( SECONDS + wait_s ))
    until (exec 3<>"/dev/tcp/$host/$port") 2>/dev/null; do
      if (( SECONDS >= deadline )); then
        echo "$prog: the store (PBD_STORE_URL) at $host:$port does not accept connections after ${wait_s} s" >&2
        exit 4
      fi
      sleep 1
    done
  fi
fi
exec "/usr/local/bin/$prog" "$@"
