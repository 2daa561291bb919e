#!/bin/bash
# Bounded load test of hexmesh-server on loopback (issue 5, "Load"): bench/load_test.py with
# the server binary taken from $BUILD_DIR (default build); builds nothing.
#
#   bench/load_test.sh [--clients 16] [--seconds 120] [--warmup 20] [--json FILE] [...]
#   BUILD_DIR=build-load bench/load_test.sh --clients 16 --seconds 120
#
# Starts $BUILD_DIR/server/hexmesh-server on 127.0.0.1:0 (--max-concurrent 2 --max-queued 2
# --max-elements 1000000 by default), runs N concurrent gRPC clients for D seconds (small,
# medium and large requests, a few over the element budget, 10% cancelled), checks every
# stream and status and the server's memory, and prints throughput, p50/p99 latency, status
# counts and peak/flatness of the resident memory. All options: bench/load_test.py --help;
# see bench/README.md. Exit status: 0 all checks held, 1 a check failed, 2 setup error.
set -euo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
BUILD_DIR=${BUILD_DIR:-build}
SERVER=$BUILD_DIR/server/hexmesh-server
if [ ! -x "$SERVER" ] && [ -x "$ROOT/$SERVER" ]; then
  SERVER=$ROOT/$SERVER   # BUILD_DIR relative to the repository, not the current directory
fi
if [ ! -x "$SERVER" ]; then
  echo "load_test.sh: $SERVER missing; build it first, e.g." >&2
  echo "  cmake -S . -B $BUILD_DIR -DCMAKE_BUILD_TYPE=Release && cmake --build $BUILD_DIR --target hexmesh_server" >&2
  exit 2
fi
case " $* " in *" -h "*|*" --help "*) exec /usr/bin/python3 "$ROOT/bench/load_test.py" --help ;; esac
exec /usr/bin/python3 "$ROOT/bench/load_test.py" --server "$SERVER" "$@"
