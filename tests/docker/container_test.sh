#!/usr/bin/env bash
# docker/ built and run for real with Podman (docs/docker.md). One part per ctest test:
#
#   images   the Debian 12 base image (docker/base-image.sh, when missing); the master and worker
#            images from docker/Dockerfile; a worker image for real games, on a WORKER_BASE that
#            holds an rcssserver-compatible server and a team where a team's image would (here
#            tests/fakes' binaries, tests/docker/rcss-base.Dockerfile). Prints the images' sizes.
#   compose  docker/compose.yaml's services (its commands, read from the file: a master and two
#            workers) started with podman commands in a pod of their own, with loopback only;
#            the master container is stopped (SIGTERM) after a few tests, the workers leave with
#            it, and the containers started again (compose up) resume; the per-test table
#            (`tests --format csv`) equals that of an --in-process run of the same config;
#            starting the master once more says the run is finished.
#   rcss     this build's dca-master outside any container, the rcss worker image inside one
#            (host network): the worker is stopped (SIGTERM) in the middle of the run and a new
#            one finishes it; every game is valid, played once and scored as the fake server
#            scores its seed, and no process of a game outlives the containers.
#
# Usage: container_test.sh images|compose|rcss SOURCE_DIR WORK_DIR TAG [BUILD_DIR]
#   TAG: the tag of this build tree's test images; BUILD_DIR (images, rcss): the build tree
#   with dca-master and tests/fakes.
# Exit codes: 0 passed, 1 failed, 77 skipped (no podman that can run containers here, or the
# images were not built; the reason is printed).
set -euo pipefail

part=$1
src=$(realpath "$2")
work=$(realpath -m "$3")/container-$part
tag=$4
build=${5:+$(realpath "$5")}
t0=$(date +%s)

master_image=localhost/dca-master:$tag
worker_image=localhost/dca-worker:$tag
rcss_base_image=localhost/dca-rcss-base:$tag
rcss_worker_image=localhost/dca-worker-rcss:$tag

skip() {
  echo "SKIP: $*"
  exit 77
}
say() { echo "[container $part +$(($(date +%s) - t0))s] $*"; }
fail() {
  echo "FAIL: $*"
  exit 1
}

# --- podman, with what this kind of sandbox needs (containers-conf.sh says what and why).
command -v podman >/dev/null ||
  skip "no podman: scripts/install-deps.sh --test installs podman, mmdebstrap, runc and catatonit (as root)"
rm -rf "$work"
mkdir -p "$work"
"$src/tests/docker/containers-conf.sh" >"$work/containers.conf"
export CONTAINERS_CONF=$work/containers.conf
have_image() { podman image exists "$1"; }
need_images() {
  local image
  for image in "$@"; do
    have_image "$image" || skip "no image $image: Container.Images makes it (it was skipped or not run)"
  done
}

# ---------------------------------------------------------------------------------------------
images() {
  [ -n "$build" ] || fail "images: BUILD_DIR (with tests/fakes) is required"
  if ! podman image exists localhost/debian:bookworm-slim; then
    command -v mmdebstrap >/dev/null || skip "no mmdebstrap to make the base image: apt-get install mmdebstrap"
    say "making the base image (docker/base-image.sh, about two minutes)"
    "$src/docker/base-image.sh" || fail "docker/base-image.sh failed"
  fi
  local out
  out=$(podman run --rm --network=none localhost/debian:bookworm-slim cat /etc/debian_version 2>&1) ||
    skip "podman cannot run a container here: $out"
  say "base image: Debian $out"

  # The build stage is shared: the second target reuses its layers (one compile of dca).
  # --network=host: apt-get reaches Debian's mirror as the host does; no bridge network is made.
  local target image
  for target in master worker; do
    image=localhost/dca-$target:$tag
    say "building $image (--target $target)"
    podman build --network=host -f "$src/docker/Dockerfile" \
      --target "$target" -t "$image" "$src" >"$work/build-$target.log" 2>&1 ||
      fail "building $image failed: $(tail -n 30 "$work/build-$target.log")"
  done

  # A team's image stand-in: the fakes where a team's image keeps rcssserver and its team.
  local context=$work/rcss-base
  mkdir -p "$context"
  cp "$build/tests/fakes/fake_rcssserver" "$build/tests/fakes/fake_team" "$context/"
  say "building $rcss_base_image and $rcss_worker_image (WORKER_BASE=$rcss_base_image)"
  podman build --network=host -f "$src/tests/docker/rcss-base.Dockerfile" \
    -t "$rcss_base_image" "$context" >"$work/build-rcss-base.log" 2>&1 ||
    fail "building $rcss_base_image failed: $(tail -n 30 "$work/build-rcss-base.log")"
  podman build --network=host -f "$src/docker/Dockerfile" --target worker \
    --build-arg "WORKER_BASE=$rcss_base_image" -t "$rcss_worker_image" "$src" \
    >"$work/build-rcss-worker.log" 2>&1 ||
    fail "building $rcss_worker_image failed: $(tail -n 30 "$work/build-rcss-worker.log")"

  # Each image runs its programs as the user dca, with every library it needs.
  for image in "$master_image:dca-master" "$worker_image:dca-worker" "$worker_image:dca-master" \
    "$rcss_worker_image:dca-worker" "$rcss_worker_image:dca-master"; do
    out=$(podman run --rm --network=none --entrypoint "${image##*:}" \
      "${image%:*}" --help 2>&1) || fail "${image##*:} --help in ${image%:*} failed: $out"
  done
  for image in "$master_image" "$worker_image" "$rcss_worker_image"; do
    out=$(podman run --rm --network=none --entrypoint id "$image" -un)
    [ "$out" = dca ] || fail "$image runs as '$out', not dca"
  done

  say "image sizes (MB = 10^6 bytes, as podman counts):"
  for image in localhost/debian:bookworm-slim "$master_image" "$worker_image" "$rcss_base_image" "$rcss_worker_image"; do
    printf '  %-48s %6.1f MB\n' "$image" "$(podman image inspect --format '{{.Size}}' "$image" | awk '{ print $1 / 1e6 }')"
  done
}

# ---------------------------------------------------------------------------------------------
# The JSON array of a service's `command:` in compose.yaml, one argument per line.
compose_command() {
  awk -v name="$1" '/^  [a-z]/ { on = ($0 ~ "^  " name ":") } on' "$src/docker/compose.yaml" |
    sed -n '/^ *command:/,/\]/p' | tr '\n' ' ' | grep -o '"[^"]*"' | tr -d '"'
}

# `dca-master tests --format csv` of the database $1 in the volume, without its header.
tests_csv() {
  podman run --rm --network=none -v "$volume:/runs" "$master_image" \
    tests --db "/runs/$1" --format csv 2>/dev/null
}
tests_in() { tests_csv "$1" | tail -n +2 | wc -l; }
state() { podman inspect --format "{{.State.$2}}" "$1"; }

compose() {
  need_images "$master_image" "$worker_image"
  # Globals: the EXIT trap uses them.
  pod=dca-compose-$$
  volume=dca-compose-$$-runs
  local master_args worker_args replicas db
  readarray -t master_args < <(compose_command master)
  readarray -t worker_args < <(compose_command worker)
  replicas=$(awk '/^  worker:/ { on = 1 } on && /replicas:/ { print $2; exit }' "$src/docker/compose.yaml")
  if [ "${master_args[0]:-}" != run ] || [ "${worker_args[0]:-}" != --connect ] || [ -z "$replicas" ]; then
    fail "could not read the services from docker/compose.yaml (master: ${master_args[*]}; worker: ${worker_args[*]}; replicas: $replicas)"
  fi
  db=$(printf '%s\n' "${master_args[@]}" | sed -n '/^--db$/{n;p}')
  [[ "$db" == /runs/* ]] || fail "compose.yaml's master has no --db /runs/..."
  db=${db#/runs/}

  # shellcheck disable=SC2317  # called by the trap
  cleanup() {
    local rc=$?
    podman pod rm -f -t 0 "$pod" >/dev/null 2>&1 || true
    podman volume rm -f "$volume" >/dev/null 2>&1 || true
    if podman pod exists "$pod" 2>/dev/null; then
      echo "FAIL: pod $pod left behind"
      rc=1
    fi
    exit "$rc"
  }
  trap cleanup EXIT

  # The compose project's network is a pod's: one network namespace for the services, with
  # nothing but loopback, and a hosts file in which "master" is the master, as compose's DNS
  # has it (podman 4.3 writes no --add-host entries without a network). Only the network is
  # shared, so each container keeps a host name, and each worker a name, of its own. The volume
  # is compose's `runs`.
  podman volume create "$volume" >/dev/null
  podman pod create --name "$pod" --share net --network none >/dev/null ||
    fail "podman pod create failed (is catatonit installed? podman builds its pause image from it)"
  printf '127.0.0.1 localhost master\n' >"$work/hosts"

  local config
  config=$(printf '%s\n' "${master_args[@]}" | sed -n '/^--config$/{n;p}')
  say "reference: dca-master run --config $config --db /runs/reference.db --in-process"
  podman run --rm --network=none -v "$volume:/runs" "$master_image" \
    run --config "$config" --db /runs/reference.db --in-process >"$work/reference.out" 2>&1 ||
    fail "the --in-process reference run failed: $(tail -n 20 "$work/reference.out")"
  tests_csv reference.db >"$work/reference.csv"
  local total=$(($(wc -l <"$work/reference.csv") - 1))
  say "reference: $total tests"

  # compose up: the master, then the workers (depends_on), each with compose's command.
  podman run -d --pod "$pod" --name "$pod-master" -v "$work/hosts:/etc/hosts:ro" -v "$volume:/runs" \
    --stop-timeout 30 "$master_image" "${master_args[@]}" >/dev/null
  local i
  for i in $(seq "$replicas"); do
    podman run -d --pod "$pod" --name "$pod-worker-$i" -v "$work/hosts:/etc/hosts:ro" --stop-timeout 30 \
      "$worker_image" "${worker_args[@]}" >/dev/null
  done
  say "up: master and $replicas workers: dca-master ${master_args[*]}; dca-worker ${worker_args[*]}"

  for _ in $(seq 240); do
    [ "$(tests_in "$db")" -ge 5 ] && break
    [ "$(state "$pod-master" Running)" = true ] ||
      fail "the master exited before 5 tests were stored: $(podman logs "$pod-master" 2>&1 | tail -n 20)"
    sleep 0.5
  done
  podman stop -t 30 "$pod-master" >/dev/null
  local stored code
  stored=$(tests_in "$db")
  code=$(state "$pod-master" ExitCode)
  [ "$code" = 0 ] || fail "the master stopped with exit code $code: $(podman logs "$pod-master" 2>&1 | tail -n 20)"
  # Into a file first: grep -q would end the pipe early, and pipefail call that a failure.
  podman logs "$pod-master" >"$work/stopped.log" 2>&1
  grep -q "^stopped after $stored tests" "$work/stopped.log" ||
    fail "the stopped master did not say 'stopped after $stored tests': $(tail -n 5 "$work/stopped.log")"
  if [ "$stored" -lt 5 ] || [ "$stored" -ge "$total" ]; then fail "stopped with $stored of $total tests stored"; fi
  # The master tells the workers it is shutting down; they leave.
  workers_leave() {
    for i in $(seq "$replicas"); do
      code=$(timeout 60 podman wait "$pod-worker-$i") || fail "worker $i still runs 60 s after the master ended"
      [ "$code" = 0 ] || fail "worker $i ended with exit code $code: $(podman logs "$pod-worker-$i" 2>&1 | tail -n 20)"
    done
  }
  workers_leave
  say "stopped the master (SIGTERM) with $stored of $total tests stored; the workers left with exit code 0"

  # compose up again: the same containers, master first.
  podman start "$pod-master" >/dev/null
  for i in $(seq "$replicas"); do podman start "$pod-worker-$i" >/dev/null; done
  code=$(timeout 300 podman wait "$pod-master") || fail "the restarted master did not end within 300 s"
  [ "$code" = 0 ] || fail "the restarted master ended with exit code $code: $(podman logs "$pod-master" 2>&1 | tail -n 20)"
  podman logs "$pod-master" >"$work/master.log" 2>&1
  grep -q "resuming: replaying $stored stored tests" "$work/master.log" ||
    fail "the restarted master did not resume from $stored stored tests: $(tail -n 20 "$work/master.log")"
  grep -q "^finished: best" "$work/master.log" || fail "the restarted master did not finish: $(tail -n 5 "$work/master.log")"
  workers_leave
  say "up again: the master resumed and finished; the workers left with exit code 0"

  tests_csv "$db" >"$work/compose.csv"
  diff -u "$work/reference.csv" "$work/compose.csv" >"$work/compose.diff" ||
    fail "the per-test table differs from the --in-process run: $(head -c 3000 "$work/compose.diff")"
  say "per-test table identical to the --in-process run ($total tests)"

  local again
  again=$(podman start -a "$pod-master" 2>&1) || fail "starting the finished master failed: $again"
  grep -q "^run already finished: best" <<<"$again" || fail "the finished run did not say so: $(tail -n 5 <<<"$again")"
  say "started once more: run already finished"
}

# ---------------------------------------------------------------------------------------------
rcss() {
  need_images "$rcss_worker_image"
  [ -x "$build/master/dca-master" ] || fail "rcss: BUILD_DIR with master/dca-master is required"
  local master=$build/master/dca-master test_tag=dca-container-$$-$RANDOM endpoint=""
  # Globals: the EXIT trap uses them.
  names=("$test_tag-worker-1" "$test_tag-worker-2")
  master_pid=""

  # Processes of the games carry DCA_TEST_TAG (rcss env below); every one is visible from here.
  tagged() { grep -lsF "DCA_TEST_TAG=$test_tag" /proc/[0-9]*/environ 2>/dev/null | cut -d/ -f3 || true; }
  # shellcheck disable=SC2317  # called by the trap
  cleanup() {
    local rc=$?
    if [ -n "$master_pid" ]; then kill -TERM "$master_pid" 2>/dev/null || true; fi
    podman rm -f -t 0 "${names[@]}" >/dev/null 2>&1 || true
    exit "$rc"
  }
  trap cleanup EXIT

  # The server and the team at the paths of the image (rcss-base.Dockerfile); games in the
  # container's /tmp. The fake server's score comes from the game's seed (checked below).
  cat >"$work/rcss.json" <<EOF
{
  "run": {"name": "container-rcss", "seed": 21},
  "design": {"initial": [11, 2, 3, 10, 9, 6, 4, 5, 7, 8]},
  "opponents": [{"name": "Kicker"}],
  "evaluation": {"kind": "rcss"},
  "rcss": {
    "server": {
      "command": ["/usr/local/bin/rcssserver"],
      "parameters": {"server::half_time": 1, "server::nr_extra_halfs": 0,
                     "server::penalty_shoot_outs": false, "server::kick_off_wait": 10,
                     "server::game_over_wait": 10},
      "env": {"DCA_TEST_TAG": "$test_tag"}
    },
    "team": {"name": "Optimised", "command": ["/opt/teams/kicker/start", "-h", "{host}", "-p", "{port}", "-t", "{team}"],
             "env": {"DCA_TEST_TAG": "$test_tag"}},
    "opponents": {"Kicker": {"command": ["/opt/teams/kicker/start", "-h", "{host}", "-p", "{port}", "-t", "{team}"],
                             "env": {"DCA_TEST_TAG": "$test_tag"}}},
    "timeouts": {"start_s": 10, "connect_s": 10, "game_s": 30, "kill_grace_s": 1}
  },
  "search": {"phase1": {"initial_games": 8, "games": 4}, "phase2": {"enabled": false}}
}
EOF
  # A port the system picks (no race with other tests), read from the master's log.
  "$master" run --config "$work/rcss.json" --db "$work/rcss.db" --bind 'tcp://127.0.0.1:*' --insecure \
    >"$work/master.out" 2>"$work/master.err" &
  master_pid=$!
  for _ in $(seq 100); do
    endpoint=$(sed -n 's/.*listening for workers on \(tcp:[^ ]*\).*/\1/p' "$work/master.err")
    [ -n "$endpoint" ] && break
    kill -0 "$master_pid" 2>/dev/null || fail "the master ended at once: $(tail -n 20 "$work/master.err")"
    sleep 0.1
  done
  [ -n "$endpoint" ] || fail "the master did not say where it listens: $(tail -n 20 "$work/master.err")"
  worker() {
    podman run -d --network=host --name "$1" "$rcss_worker_image" \
      --connect "$endpoint" --slots 2 --name "$1" >/dev/null
  }
  done_games() { "$master" matches --db "$work/rcss.db" --status "done" --format csv 2>/dev/null | tail -n +2 | wc -l; }
  worker "${names[0]}"
  say "master outside ($endpoint), worker ${names[0]} in $rcss_worker_image"
  for _ in $(seq 240); do
    [ -e "$work/rcss.db" ] && [ "$(done_games)" -ge 10 ] && break
    kill -0 "$master_pid" 2>/dev/null || fail "the master ended early: $(tail -n 20 "$work/master.err")"
    sleep 0.5
  done
  [ "$(done_games)" -ge 10 ] || fail "fewer than 10 games done after 120 s: $(podman logs "${names[0]}" 2>&1 | tail -n 20)"
  local in_container
  in_container=$(podman top "${names[0]}" comm 2>/dev/null | tail -n +2 | sort | uniq -c | tr -s ' ' | tr '\n' ',')
  podman stop -t 60 "${names[0]}" >/dev/null
  local code
  code=$(state "${names[0]}" ExitCode)
  [ "$code" = 0 ] || fail "worker ${names[0]} stopped with exit code $code: $(podman logs "${names[0]}" 2>&1 | tail -n 20)"
  [ -z "$(tagged)" ] || fail "processes of games outlived the stopped worker: $(tagged | tr '\n' ' ')"
  say "stopped ${names[0]} (SIGTERM) after $(done_games) games (its processes then:$in_container); no game process left"

  worker "${names[1]}"
  for _ in $(seq 600); do
    kill -0 "$master_pid" 2>/dev/null || break
    sleep 0.5
  done
  kill -0 "$master_pid" 2>/dev/null && fail "the master still runs 300 s after ${names[1]} started: $(tail -n 20 "$work/master.err")"
  local rc=0
  wait "$master_pid" || rc=$?
  master_pid=""
  [ "$rc" = 0 ] || fail "the master ended with exit code $rc: $(tail -n 20 "$work/master.err")"
  grep -q "^finished: best" "$work/master.out" || fail "the master did not finish: $(tail -n 5 "$work/master.out")"
  code=$(timeout 60 podman wait "${names[1]}") || fail "worker ${names[1]} still runs 60 s after the run finished"
  [ "$code" = 0 ] || fail "worker ${names[1]} ended with exit code $code: $(podman logs "${names[1]}" 2>&1 | tail -n 20)"
  [ -z "$(tagged)" ] || fail "processes of games outlived the workers: $(tagged | tr '\n' ' ')"

  # Every game: done, played once, no failure, by one of the two containers, and the goals the
  # fake server gives its seed (left seed % 4, right seed / 4 % 3; reported from the optimised
  # team's side).
  "$master" matches --db "$work/rcss.db" --format csv >"$work/matches.csv"
  local summary
  summary=$(awk -F, -v w1="${names[0]}" -v w2="${names[1]}" '
    NR == 1 {
      for (i = 1; i <= NF; ++i) col[$i] = i
      split("seed side status attempts failure goals_for goals_against worker", need, " ")
      for (i in need) if (!(need[i] in col)) { print "no column " need[i] > "/dev/stderr"; exit 1 }
      next
    }
    {
      games++
      seed = $col["seed"]; left = seed % 4; right = int(seed / 4) % 3
      want_for = ($col["side"] == "left") ? left : right
      want_against = ($col["side"] == "left") ? right : left
      if ($col["status"] != "done" || $col["attempts"] != 1 || $col["failure"] != "" ||
          $col["goals_for"] != want_for || $col["goals_against"] != want_against ||
          ($col["worker"] != w1 && $col["worker"] != w2)) {
        if (++bad <= 5) print "bad game: " $0 > "/dev/stderr"
      }
      by[$col["worker"]]++
    }
    END { printf "%d %d %d %d\n", games, bad, by[w1], by[w2] }' "$work/matches.csv") ||
    fail "cannot check $work/matches.csv"
  read -r games bad first second <<<"$summary"
  if [ "$games" -le 10 ] || [ "$bad" != 0 ]; then
    fail "$bad of $games games are not valid, played once and scored by their seed (matches: $work/matches.csv)"
  fi
  if [ "$first" = 0 ] || [ "$second" = 0 ]; then
    fail "the games were not shared by both workers (${names[0]}: $first, ${names[1]}: $second)"
  fi
  say "$games games, every one valid, played once, scored by its seed: $first by ${names[0]}, $second by ${names[1]}"
}

case "$part" in
  images | compose | rcss) "$part" ;;
  *) fail "unknown part '$part' (images, compose or rcss)" ;;
esac
say "passed"
