#!/usr/bin/env bash
# Installs the Debian packages dca builds with (and, with --test, those its test suite uses),
# if any is missing. Idempotent.
set -euo pipefail

packages=(
  cmake g++ make pkg-config
  libzmq3-dev cppzmq-dev nlohmann-json3-dev libsqlite3-dev libspdlog-dev libcli11-dev
  libgtest-dev sqlite3 zlib1g-dev libglpk-dev libcpp-httplib-dev
)
# The report test renders the HTML page in headless Chromium; Graphviz draws its constraint
# graph.
test_packages=(chromium graphviz fonts-dejavu-core)
# The container tests (tests/docker, Slurm.ContainerRun) build and run the images with podman on
# a base image mmdebstrap makes; runc because crun refuses some machines' cgroups, catatonit for
# the pause image of podman's pods; Charliecloud for Slurm.Nodes.charliecloud, which runs the
# worker image without root. Best effort: where they cannot be had those tests skip.
container_packages=(podman runc mmdebstrap catatonit charliecloud)

sudo=""
[ "$(id -u)" -ne 0 ] && sudo="sudo"
updated=no
# Installs those of the packages "$@" that are missing.
install_missing() {
  local missing=() p
  for p in "$@"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  [ ${#missing[@]} -gt 0 ] || return 0
  echo "installing: ${missing[*]}"
  if [ "$updated" = no ]; then
    $sudo apt-get update -qq
    updated=yes
  fi
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
}

if [ "${1:-}" = "--test" ]; then
  install_missing "${packages[@]}" "${test_packages[@]}"
  install_missing "${container_packages[@]}" ||
    echo "could not install ${container_packages[*]}: the container tests will be skipped"
else
  install_missing "${packages[@]}"
fi
