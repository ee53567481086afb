#!/usr/bin/env bash
# docker/ agrees with the build, without a container engine (container_test.sh builds and runs
# the images where podman can be had; this test runs everywhere, in seconds):
#
#  - the build stage installs exactly the packages=(...) of scripts/install-deps.sh;
#  - each runtime list installs exactly the Debian packages that hold the shared libraries its
#    binary links (readelf NEEDED, resolved with ldd, owned per dpkg -S), apart from libc6,
#    libgcc-s1 and libstdc++6, which every Debian base image has; the master stage installs
#    the master's list, the worker stage both (it holds dca-master too);
#  - the binaries the stages copy are the build's (master/dca-master, worker/dca-worker), the
#    master stage's entry point is dca-master, the worker stage's dca-worker;
#  - every /usr/share/dca/configs/ file that compose.yaml or docs/docker.md names is in
#    configs/, which the Dockerfile copies there;
#  - every option compose.yaml gives dca-master run or dca-worker is one they accept.
#
# Usage: files_test.sh DCA_MASTER DCA_WORKER SOURCE_DIR
set -euo pipefail

master=$1
worker=$2
src=$3
dockerfile=$src/docker/Dockerfile
compose=$src/docker/compose.yaml
failures=0
checks=0

ok() {
  checks=$((checks + 1))
  echo "ok   $*"
}
bad() {
  checks=$((checks + 1))
  failures=$((failures + 1))
  echo "FAIL $*"
}
words() { tr -s ' \t\n' '\n' | sed '/^$/d' | sort -u; }

# Lines of one stage of the Dockerfile, comments dropped and continuation lines joined.
stage() {
  awk -v name="$1" '
    /^FROM / { on = (toupper($(NF-1)) == "AS" && $NF == name); next }
    on' "$dockerfile" | sed 's/^[[:space:]]*#.*//' | sed -e ':a' -e '/\\$/N; s/\\\n/ /; ta'
}
# The packages an `apt-get install ... --no-install-recommends P...` line installs.
installed_by() { sed -n 's/.*apt-get install[^&]*--no-install-recommends\([^&]*\).*/\1/p' | words; }
# The value of a global ARG NAME="..." of the Dockerfile.
arg_value() { sed -n "s/^ARG $1=\"\(.*\)\"$/\1/p" "$dockerfile" | words; }

compare() {
  local what=$1 want=$2 have=$3
  if [ "$want" = "$have" ]; then
    ok "$what: $(echo "$have" | tr '\n' ' ')"
  else
    bad "$what differ (< wanted, > in docker/Dockerfile):"
    diff <(echo "$want") <(echo "$have") | sed -n 's/^\([<>]\)/     \1/p' || true
  fi
}

# --- build stage against scripts/install-deps.sh
deps=$(awk '/^packages=\(/ { on = 1 } on { print; if (/\)/) exit }' "$src/scripts/install-deps.sh" |
  sed 's/#.*//; s/packages=(//; s/)//' | words)
[ -n "$deps" ] || bad "no packages=(...) array in scripts/install-deps.sh"
compare "build stage packages = scripts/install-deps.sh packages" "$deps" "$(stage build | installed_by)"

# --- runtime stages against the libraries the binaries link
base_packages="libc6 libgcc-s1 libstdc++6"
needed_packages() {
  local binary=$1 so path real pkg
  readelf -d "$binary" | sed -n 's/.*Shared library: \[\(.*\)\]/\1/p' | while read -r so; do
    path=$(ldd "$binary" | awk -v so="$so" '$1 == so { print $3 }')
    [ -n "$path" ] || { echo "UNRESOLVED:$so"; continue; }
    real=$(readlink -f "$path")
    # dpkg knows a file by the path its package ships, /lib or /usr/lib (merged /usr).
    pkg=$(dpkg -S "$real" 2>/dev/null || dpkg -S "${real#/usr}" 2>/dev/null || echo "UNOWNED:$real")
    echo "${pkg%%:*}"
  done | words
}
if command -v dpkg >/dev/null && command -v readelf >/dev/null; then
  for pair in "master:$master:MASTER_PACKAGES" "worker:$worker:WORKER_PACKAGES"; do
    IFS=: read -r name binary var <<<"$pair"
    want=$(needed_packages "$binary" | grep -vxF -f <(echo "$base_packages" | words) || true)
    compare "$name runtime packages ($var) = packages of $(basename "$binary")'s libraries" \
      "$want" "$(arg_value "$var")"
  done
else
  echo "note no dpkg/readelf: runtime packages not checked"
fi
# stage:list of packages it installs
for pair in master:MASTER_PACKAGES worker:WORKER_PACKAGES worker:MASTER_PACKAGES; do
  IFS=: read -r name var <<<"$pair"
  if stage "$name" | installed_by | grep -qxF "\${$var}"; then
    ok "$name stage installs \${$var}"
  else
    bad "$name stage does not apt-get install \${$var}"
  fi
done

# --- binaries: built where the Dockerfile takes them from, copied in and run
for pair in "master:$master" "worker:$worker"; do
  IFS=: read -r name binary <<<"$pair"
  exe=dca-$name
  rel="$(basename "$(dirname "$binary")")/$(basename "$binary")"
  if [ "$rel" = "$name/$exe" ] && stage build | grep -qF "/build/$name/$exe" && stage build | grep -qF "/out/$exe"; then
    ok "build stage takes /build/$rel, where CMake puts $exe"
  else
    bad "CMake builds $exe as $rel; the build stage must take it from /build/$rel to /out/$exe"
  fi
  if stage "$name" | grep -qF "ENTRYPOINT [\"$exe\"]"; then
    ok "$name stage runs $exe"
  else
    bad "$name stage: ENTRYPOINT [\"$exe\"] expected"
  fi
done
# stage:binary it holds
for pair in master:dca-master worker:dca-worker worker:dca-master; do
  IFS=: read -r name exe <<<"$pair"
  if stage "$name" | grep -qF "COPY --from=build /out/$exe /usr/local/bin/$exe"; then
    ok "$name stage copies /usr/local/bin/$exe"
  else
    bad "$name stage: COPY --from=build /out/$exe /usr/local/bin/$exe expected"
  fi
done

# --- config paths
for name in master worker; do
  if stage "$name" | grep -qF "COPY configs/ /usr/share/dca/configs/"; then
    ok "$name stage copies configs/ to /usr/share/dca/configs/"
  else
    bad "$name stage does not COPY configs/ /usr/share/dca/configs/"
  fi
done
for file in "$compose" "$src/docs/docker.md"; do
  [ -e "$file" ] || { bad "$file missing"; continue; }
  while read -r path; do
    if [ -f "$src/configs/${path#/usr/share/dca/configs/}" ]; then
      ok "$(basename "$file") names $path, which is configs/${path#/usr/share/dca/configs/}"
    else
      bad "$(basename "$file") names $path, but configs/${path#/usr/share/dca/configs/} does not exist"
    fi
  done < <(grep -o '/usr/share/dca/configs/[A-Za-z0-9_.-][A-Za-z0-9_.-]*' "$file" | sort -u)
done

# --- options compose.yaml passes
service() { awk -v name="$1" '/^  [a-z]/ { on = ($0 ~ "^  " name ":") } on' "$compose"; }
check_options() {
  local name=$1 label=$2 help=$3 option
  for option in $(service "$name" | sed -n 's/^ *command: *//p; /^ *"/p' | grep -o -- '"--[a-z-]*"' | tr -d '"' | sort -u); do
    if grep -qE -- "(^|[ ,])$option([ ,=]|$)" <<<"$help"; then
      ok "compose $name: $option is an option of $label"
    else
      bad "compose $name: $option is not an option the binary accepts"
    fi
  done
}
check_options master "dca-master run" "$("$master" run --help 2>&1)"
check_options worker dca-worker "$("$worker" --help 2>&1)"
if service master | grep -qF '"run"'; then ok "compose master runs dca-master run"; else bad "compose master: no run"; fi

echo "$((checks - failures)) passed, $failures failed"
[ "$failures" -eq 0 ]
