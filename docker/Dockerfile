# syntax=docker/dockerfile:1
# dca container images (docs/docker.md): one build stage, two slim runtime stages. Build from the
# repository's root, with podman or docker:
#
#   podman build -f docker/Dockerfile --target master -t dca-master .
#   podman build -f docker/Dockerfile --target worker -t dca-worker .
#   podman build -f docker/Dockerfile --target worker \
#       --build-arg WORKER_BASE=registry.example.org/my-team/rcss:bookworm -t dca-worker-rcss .
#
# Everything comes from Debian 12 (bookworm) packages, as on a bare machine; where no registry
# is reachable, docker/base-image.sh makes debian:bookworm-slim from Debian's mirror.
# tests/docker builds and runs these images (ctest -L container), and its Container.FilesMatchBuild
# keeps this file in step with the build: the build stage's packages are those of
# scripts/install-deps.sh, the runtime lists are exactly the packages that hold the libraries
# the binaries link, and the binaries and config paths exist.

# The base of the build and master stages.
ARG DEBIAN_IMAGE=debian:bookworm-slim
# The base of the worker stage: where rcssserver and the teams come from for real games. Any
# image built on Debian 12 (the runtime libraries below are bookworm's); the default has
# neither, which is enough for surrogate games. Teams can also be mounted (docs/docker.md).
ARG WORKER_BASE=debian:bookworm-slim
# Runtime libraries, one list per binary (the packages of the sonames `readelf -d` lists;
# libc6, libgcc-s1 and libstdc++6 are in every Debian base image). The stages clean apt's
# caches themselves: not every base image does it on its own, as Docker Hub's do.
ARG MASTER_PACKAGES="libzmq5 libsqlite3-0 libspdlog1.10 libfmt9 libglpk40 libcpp-httplib0.11"
ARG WORKER_PACKAGES="libzmq5 libspdlog1.10 libfmt9 zlib1g"

# ---------------------------------------------------------------------------------------------
FROM ${DEBIAN_IMAGE} AS build
# The packages=(...) of scripts/install-deps.sh, word for word (libgtest-dev and sqlite3 too,
# although the image builds no tests: one list to keep in step).
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
      cmake g++ make pkg-config \
      libzmq3-dev cppzmq-dev nlohmann-json3-dev libsqlite3-dev libspdlog-dev libcli11-dev \
      libgtest-dev sqlite3 zlib1g-dev libglpk-dev libcpp-httplib-dev \
 && rm -rf /var/lib/apt/lists/*
WORKDIR /src
# Only what the binaries are built from, so that a change to the docs, tests or configs keeps
# the cached compile.
COPY CMakeLists.txt ./
COPY cmake/ cmake/
COPY common/ common/
COPY master/ master/
COPY worker/ worker/
# The binaries only: the test suite runs on the build machines (scripts/test.sh), not here.
RUN cmake -S . -B /build -DCMAKE_BUILD_TYPE=RelWithDebInfo -DDCA_WERROR=ON -DDCA_BUILD_TESTS=OFF \
      -DDCA_BUILD_BENCH=OFF \
 && cmake --build /build -j"$(nproc)" --target dca-master dca-worker \
 && mkdir -p /out \
 && strip -o /out/dca-master /build/master/dca-master \
 && strip -o /out/dca-worker /build/worker/dca-worker

# ---------------------------------------------------------------------------------------------
# dca-master: runs a search, keeps it in a SQLite file under /runs, answers the queries.
FROM ${DEBIAN_IMAGE} AS master
ARG MASTER_PACKAGES
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends ${MASTER_PACKAGES} \
 && apt-get clean && rm -rf /var/lib/apt/lists/* \
 && useradd --system --create-home --home-dir /var/lib/dca --shell /usr/sbin/nologin dca \
 && mkdir -p /runs && chown dca:dca /runs
COPY --from=build /out/dca-master /usr/local/bin/dca-master
# The example configs, e.g. /usr/share/dca/configs/demo.json (relative paths in a config are
# resolved against its folder, so configs/ goes in whole).
COPY configs/ /usr/share/dca/configs/
USER dca
WORKDIR /runs
VOLUME ["/runs"]
EXPOSE 5555
# SIGTERM (docker stop) stops the run cleanly: every finished game is in the file.
STOPSIGNAL SIGTERM
ENTRYPOINT ["dca-master"]
CMD ["--help"]

# ---------------------------------------------------------------------------------------------
# dca-worker: plays games for a master; needs only --connect (and --keys across a network). It
# holds dca-master and the configs too, so that this one image runs a whole Slurm job
# (DCA_CONTAINER in slurm/dca.sbatch, docs/slurm.md) on nodes that have nothing installed.
FROM ${WORKER_BASE} AS worker
ARG MASTER_PACKAGES
ARG WORKER_PACKAGES
# A base image may end as another user; installing needs root.
USER root
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends ${WORKER_PACKAGES} ${MASTER_PACKAGES} \
 && apt-get clean && rm -rf /var/lib/apt/lists/* \
 && (id dca >/dev/null 2>&1 || useradd --system --create-home --home-dir /var/lib/dca --shell /usr/sbin/nologin dca)
COPY --from=build /out/dca-worker /usr/local/bin/dca-worker
COPY --from=build /out/dca-master /usr/local/bin/dca-master
COPY configs/ /usr/share/dca/configs/
# Real games: rcssserver and the teams are in WORKER_BASE or mounted (e.g. -v ./teams:/opt/teams:ro),
# at the paths the config's rcss command templates name; game directories go to $TMPDIR or /tmp.
USER dca
WORKDIR /var/lib/dca
# SIGTERM (docker stop): games in progress are finished and reported, then the worker exits
# (--on-term abandon ends them at once instead).
STOPSIGNAL SIGTERM
ENTRYPOINT ["dca-worker"]
CMD ["--help"]
