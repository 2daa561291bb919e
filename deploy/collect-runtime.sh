#!/usr/bin/env bash
# Build stage of deploy/Dockerfile: puts the binaries into OUT/bin and writes
# OUT/runtime-packages.txt, the Debian packages that own the shared libraries they load
# (from ldd, so a library added to the build cannot be forgotten in the runtime image).
# Usage: deploy/collect-runtime.sh BUILD_DIR OUT
set -euo pipefail
build=$1 out=$2
mkdir -p "$out/bin"

cp "$build/client/hexmesh" "$out/bin/hexmesh"
if [[ -x "$build/server/hexmesh-server" ]]; then
  cp "$build/server/hexmesh-server" "$out/bin/hexmesh-server"
elif [[ "${HEXMESH_ALLOW_NO_SERVER:-0}" == 1 ]]; then
  echo "collect-runtime: no $build/server/hexmesh-server; image without the server" >&2
else
  echo "collect-runtime: $build/server/hexmesh-server was not built" >&2
  exit 1
fi
strip --strip-unneeded "$out"/bin/*

libs=$(for bin in "$out"/bin/*; do ldd "$bin"; done |
  awk '$2 == "=>" && $3 ~ /^\// { print $3 } $1 ~ /^\// { print $1 }' | sort -u)
packages=()
for lib in $libs; do
  # usrmerge: a library may be registered under /lib or /usr/lib, and ldd may name a symlink.
  owner=
  for path in "$lib" "$(readlink -f "$lib")" "${lib/#\/lib\//\/usr\/lib\/}" \
              "${lib/#\/usr\/lib\//\/lib\/}" "${lib/#\/lib64\//\/usr\/lib64\/}"; do
    if owner=$(dpkg -S "$path" 2>/dev/null); then break; fi
    owner=
  done
  if [[ -z "$owner" ]]; then
    echo "collect-runtime: no Debian package owns $lib" >&2
    exit 1
  fi
  packages+=("${owner%%:*}")
done
printf '%s\n' "${packages[@]}" | sed 's/,.*//' | sort -u > "$out/runtime-packages.txt"
echo "collect-runtime: runtime packages: $(tr '\n' ' ' < "$out/runtime-packages.txt")"
if grep -E -e '-dev$' "$out/runtime-packages.txt"; then
  echo "collect-runtime: a -dev package would be needed at run time" >&2
  exit 1
fi
