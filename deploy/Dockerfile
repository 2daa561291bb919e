# hexmesh container image: hexmesh-server (PID 1 is tini) and the hexmesh CLI.
#
#   podman --runtime runc build --pull=never --network host \
#     --ignorefile deploy/Dockerfile.dockerignore -f deploy/Dockerfile -t hexmesh:dev .
#   (docker build -f deploy/Dockerfile . picks deploy/Dockerfile.dockerignore up by itself)
#
# The context is the repository root. deploy/test-container.sh builds and tests it on a
# machine without registry access (base image made with debootstrap); see README.md,
# "Deployment".
#
# Build arguments:
#   BASE            the Debian 12 base image (default debian:bookworm-slim)
#   JOBS            parallel compile jobs (default: all cores of the build machine)
#   CTEST_ARGS      which tests the build stage runs; default every test except the ones
#                   that need podman or kubectl themselves (labels container and k8s)
#   HEXMESH_ALLOW_NO_SERVER  1: an image with the CLI only, while there is no server
ARG BASE=docker.io/library/debian:bookworm-slim

############################################################################## build stage
FROM ${BASE} AS build
# On every layer of both stages, so that deploy/test-container.sh prunes only its own.
LABEL org.hexmesh.image=build
ARG JOBS=
ARG CTEST_ARGS="-LE container|k8s"
# 1: build the image even though there is no hexmesh-server yet (development only)
ARG HEXMESH_ALLOW_NO_SERVER=0
ENV DEBIAN_FRONTEND=noninteractive

# The -dev packages first, alone, so that this layer is reused while only sources change.
# The same script as on a developer's machine, without podman & co (HEXMESH_DEPS_NO_DEPLOY).
COPY scripts/install-deps.sh /src/scripts/install-deps.sh
RUN t0=$(date +%s) \
 && HEXMESH_DEPS_NO_DEPLOY=1 /src/scripts/install-deps.sh \
 && rm -rf /var/lib/apt/lists/* /var/cache/apt/archives/*.deb \
 && echo "Dockerfile: build packages installed in $(($(date +%s) - t0)) s"

COPY . /src
WORKDIR /src
RUN set -eu; \
    t0=$(date +%s); \
    cmake -S . -B build -DCMAKE_BUILD_TYPE=Release; \
    cmake --build build -j"${JOBS:-$(nproc)}"; \
    t1=$(date +%s); \
    echo "Dockerfile: ctest $CTEST_ARGS"; \
    ctest --test-dir build --output-on-failure $CTEST_ARGS; \
    echo "Dockerfile: build $((t1 - t0)) s, tests $(($(date +%s) - t1)) s"

# The binaries and the Debian packages owning the libraries they load, for the runtime stage.
RUN deploy/collect-runtime.sh build /out

############################################################################ runtime stage
FROM ${BASE} AS runtime
LABEL org.hexmesh.image=runtime
ENV DEBIAN_FRONTEND=noninteractive
COPY --from=build /out/runtime-packages.txt /usr/share/doc/hexmesh/runtime-packages.txt
RUN set -eux; \
    apt-get update -qq; \
    xargs apt-get install -y -qq --no-install-recommends tini \
      < /usr/share/doc/hexmesh/runtime-packages.txt; \
    apt-get clean; \
    rm -rf /var/lib/apt/lists/* /var/cache/apt/*.bin /var/log/apt /var/log/dpkg.log; \
    groupadd --system --gid 10001 hexmesh; \
    useradd --system --uid 10001 --gid 10001 --home-dir /nonexistent --no-create-home \
            --shell /usr/sbin/nologin hexmesh

COPY --from=build /out/bin/ /usr/local/bin/
# Every library resolves, and the CLI starts, in the final image.
RUN set -eu; \
    for bin in /usr/local/bin/hexmesh*; do \
      if ldd "$bin" | grep 'not found'; then echo "$bin: missing libraries" >&2; exit 1; fi; \
    done; \
    hexmesh --version

LABEL org.opencontainers.image.title="hexmesh" \
      org.opencontainers.image.description="All-hex FE mesh generation service (gRPC)" \
      org.opencontainers.image.base.name="debian:bookworm-slim"

# Non-root, numeric so that Kubernetes' runAsNonRoot can check it.
USER 10001:10001
WORKDIR /tmp
# 50051: gRPC (MeshService, grpc.health.v1, reflection); 9090: Prometheus metrics;
# 8081: plaintext grpc.health.v1 only, for probes when 50051 serves TLS (--health-listen, as
# deploy/k8s passes it).
EXPOSE 50051 9090 8081
STOPSIGNAL SIGTERM
# tini reaps and forwards SIGTERM, so the server drains (NOT_SERVING, in-flight calls
# finish, exit 0). Kubernetes' args replace CMD, so they must repeat --listen.
ENTRYPOINT ["/usr/bin/tini", "--", "/usr/local/bin/hexmesh-server"]
CMD ["--listen", "0.0.0.0:50051", "--metrics-listen", "0.0.0.0:9090", "--health-listen", "0.0.0.0:8081", "--log-json"]
