#!/usr/bin/env bash
# docker/ agrees with the build, without a Docker engine (none runs on the development and CI
# machines, so the images are not built here):
#
#  - the build stage installs exactly the packages=(...) of scripts/install-deps.sh;
#  - each runtime stage installs exactly the Debian packages that hold the shared libraries its
#    binary links (readelf NEEDED, resolved with ldd, owned per dpkg -S), apart from libc6,
#    libgcc-s1 and libstdc++6, which every Debian base image has;
#  - the binaries the stages copy are the build's (master/dca-master, worker/dca-worker) and
#    are the stages' entry points;
#  - every /usr/share/dca/configs/ file that compose.yaml or docs/docker.md names is in
#    configs/, which the Dockerfile copies there;
#  - every option compose.yaml gives dca-master run or dca-worker is one they accept.
#
# Usage: docker_files_test.sh DCA_MASTER DCA_WORKER SOURCE_DIR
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
    compare "$name stage runtime packages ($var) = packages of $(basename "$binary")'s libraries" \
      "$want" "$(arg_value "$var")"
    if stage "$name" | installed_by | grep -qxF "\${$var}"; then
      ok "$name stage installs \${$var}"
    else
      bad "$name stage does not apt-get install \${$var}"
    fi
  done
else
  echo "note no dpkg/readelf: runtime packages not checked"
fi

# --- binaries: built where the Dockerfile takes them from, copied in and run
for pair in "master:$master" "worker:$worker"; do
  IFS=: read -r name binary <<<"$pair"
  exe=dca-$name
  rel="$(basename "$(dirname "$binary")")/$(basename "$binary")"
  if [ "$rel" = "$name/$exe" ] && stage build | grep -qF "/build/$name/$exe"; then
    ok "build stage takes /build/$rel, where CMake puts $exe"
  else
    bad "CMake builds $exe as $rel; the build stage must take it from /build/$rel"
  fi
  if stage "$name" | grep -qF "COPY --from=build /out/$exe /usr/local/bin/$exe" &&
    stage build | grep -qF "/out/$exe" &&
    stage "$name" | grep -qF "ENTRYPOINT [\"$exe\"]"; then
    ok "$name stage copies /usr/local/bin/$exe and runs it"
  else
    bad "$name stage: COPY --from=build /out/$exe /usr/local/bin/$exe and ENTRYPOINT [\"$exe\"] expected"
  fi
done

# --- config paths
if stage master | grep -qF "COPY configs/ /usr/share/dca/configs/"; then
  ok "master stage copies configs/ to /usr/share/dca/configs/"
else
  bad "master stage does not COPY configs/ /usr/share/dca/configs/"
fi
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
