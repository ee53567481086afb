#!/usr/bin/env bash
# Prints the containers.conf the container tests run podman with (CONTAINERS_CONF=FILE), for a
# sandbox like the development and CI machines (docs/docker.md#podman-in-a-sandbox):
#  - runc: crun, podman's first choice, refuses this kind of machine's hybrid cgroups;
#  - cgroupfs: there is no systemd to manage cgroups;
#  - limits a sandbox lets a container set: podman's defaults (the most the kernel allows) are
#    refused, so the caller's open files and at most 4096 processes.
# A file, not flags, because `podman pod create` takes no --ulimit for its infra container.
set -euo pipefail

processes=$(ulimit -Hu)
if [ "$processes" = unlimited ] || [ "$processes" -gt 4096 ]; then processes=4096; fi
echo "[containers]"
echo "default_ulimits = [\"nofile=$(ulimit -Hn):$(ulimit -Hn)\", \"nproc=$processes:$processes\"]"
echo "[engine]"
echo "cgroup_manager = \"cgroupfs\""
if command -v runc >/dev/null; then echo "runtime = \"runc\""; fi
