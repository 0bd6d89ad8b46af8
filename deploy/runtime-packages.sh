#!/usr/bin/env bash
# Prints, one per line and sorted, the Debian packages that hold the shared
# libraries the given executables load (ldd): the runtime package list of a
# container's slim stage, derived from the binaries built from the one build
# list deploy/debian-packages.txt instead of kept by hand.
#   deploy/runtime-packages.sh build/services/pbd-gateway [more binaries...]
# Fails, naming the library, when a library is missing or no package owns it.
set -euo pipefail
[ $# -gt 0 ] || { echo "usage: $0 BINARY..." >&2; exit 2; }
owner() {
  # Merged /usr: ldd may print /lib/... where dpkg knows /usr/lib/... (or the
  # other way round), and a symlink where dpkg knows its target.
  local lib="$1" cand
  for cand in "$lib" "${lib#/usr}" "/usr$lib" "$(readlink -f "$lib")" \
              "$(readlink -f "$lib" | sed 's#^/usr##')"; do
    [ -n "$cand" ] || continue
    if dpkg-query -S "$cand" 2>/dev/null | head -1 | cut -d: -f1; then return 0; fi
  done
  return 1
}
pkgs=()
for bin in "$@"; do
  while read -r lib; do
    if [ "$lib" = "not" ]; then echo "runtime-packages: $bin: a library is not found (ldd)" >&2; exit 1; fi
    p="$(owner "$lib")" || { echo "runtime-packages: no Debian package owns $lib ($bin)" >&2; exit 1; }
    pkgs+=("$p")
  done < <(ldd "$bin" | awk '/=> not found/ {print "not"; next} /=> \// {print $3} /^\s*\/[^ ]+ \(/ {print $1}')
done
printf '%s\n' "${pkgs[@]}" | sort -u
