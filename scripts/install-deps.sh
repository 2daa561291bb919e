#!/usr/bin/env bash
# Installs the Debian packages hexmesh needs to build and test, and only the missing ones.
# Idempotent and quick when everything is present (dpkg-query only, no apt-get at all).
# Usage: scripts/install-deps.sh   (as root, or with sudo available)
set -euo pipefail

PACKAGES=(
  cmake g++ make pkg-config
  libgrpc++-dev protobuf-compiler-grpc libprotobuf-dev protobuf-compiler libssl-dev
  libeigen3-dev libspdlog-dev libgtest-dev libcli11-dev prometheus-cpp-dev
  python3-meshio python3-numpy gmsh python3-gmsh python3-grpcio python3-grpc-tools
  openssl  # tests/server/security_test.py makes its CA and certificates with it
  python3-ezdxf  # tests/io/check_geometry_readers.py makes its DXF files with it
  clang libclang-rt-dev  # tests/fuzz: libFuzzer (-fsanitize=fuzzer) for the geometry readers
)
# The container test (deploy/test-container.sh): podman with runc, debootstrap for the base
# image. Left out with HEXMESH_DEPS_NO_DEPLOY=1 (the image's own build stage does that).
if [[ "${HEXMESH_DEPS_NO_DEPLOY:-0}" != 1 ]]; then
  PACKAGES+=(podman runc debootstrap)
fi

missing=()
for pkg in "${PACKAGES[@]}"; do
  status=$(dpkg-query -W -f='${db:Status-Status}' "$pkg" 2>/dev/null || true)
  if [[ "$status" != "installed" ]]; then
    missing+=("$pkg")
  fi
done

if [[ ${#missing[@]} -eq 0 ]]; then
  echo "install-deps: all ${#PACKAGES[@]} packages present"
  exit 0
fi

echo "install-deps: installing ${missing[*]}"
SUDO=()
if [[ $(id -u) -ne 0 ]]; then
  if command -v sudo >/dev/null 2>&1; then
    SUDO=(sudo)
  else
    echo "install-deps: not root and no sudo; install these packages: ${missing[*]}" >&2
    exit 1
  fi
fi
export DEBIAN_FRONTEND=noninteractive
"${SUDO[@]}" apt-get update -qq
"${SUDO[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
