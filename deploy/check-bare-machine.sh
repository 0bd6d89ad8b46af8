#!/usr/bin/env bash
# Proves the README's commands on a bare machine: builds a podman image from
# a minimal Debian 12 rootfs (debootstrap, no registry needed) with a clean
# clone of this repository's HEAD, and runs `./run.sh test` and
# `./run.sh demo` inside it (deploy/bare-machine.Containerfile).
#   deploy/check-bare-machine.sh            # log in build/bare-machine.log
# Needs root (debootstrap, podman). Takes 15-30 minutes: every package of
# deploy/debian-packages.txt is installed from scratch.
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
work="${PBD_BARE_WORK:-/var/tmp/pbd-bare-machine}"
log="$repo/build/bare-machine.log"
mkdir -p "$work" "$repo/build"

need=()
for p in podman runc debootstrap; do command -v "$p" >/dev/null || need+=("$p"); done
[ -x /usr/sbin/runc ] || need+=(runc)
if [ ${#need[@]} -gt 0 ]; then
  apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q "${need[@]}"
fi

# Runtime flags hosts like the CI machine need: runc, because crun fails with
# cgroups in hybrid mode; lower ulimits, because the host's hard limits are
# below podman's defaults and cannot be raised.
pod=(podman --runtime /usr/sbin/runc)
limits=(--ulimit nofile=4096:4096 --ulimit nproc=4096:4096)

if ! "${pod[@]}" image exists localhost/debian:bookworm; then
  rm -rf "$work/rootfs"
  debootstrap --variant=minbase bookworm "$work/rootfs"
  tar -C "$work/rootfs" -c . | "${pod[@]}" import - localhost/debian:bookworm
fi

rm -rf "$work/src"
git clone -q --no-local "$repo" "$work/src"
echo "bare-machine check of $(git -C "$work/src" rev-parse --short HEAD); log: $log"
if "${pod[@]}" build "${limits[@]}" --no-cache --build-arg BASE=localhost/debian:bookworm \
     -t localhost/pbd-bare-check -f "$work/src/deploy/bare-machine.Containerfile" "$work/src" >"$log" 2>&1; then
  echo "bare-machine check passed: $(grep -E 'tests passed|reported down' "$log" | tr '\n' ' ')"
else
  echo "bare-machine check FAILED; last lines of $log:" >&2
  tail -30 "$log" >&2
  exit 1
fi
