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
if [ "${1:-}" = "--test" ]; then
  packages+=("${test_packages[@]}")
fi

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi

sudo=""
[ "$(id -u)" -ne 0 ] && sudo="sudo"
echo "installing: ${missing[*]}"
$sudo apt-get update -qq
DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
