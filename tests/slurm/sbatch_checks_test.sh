#!/usr/bin/env bash
# The refusals of slurm/dca.sbatch, without a Slurm cluster: each must stop the script with exit
# code 2 and its reason before anything is started or written. The script runs here outside
# Slurm with a made-up SLURM_JOB_ID; `stat` is replaced by a shim that reports NFS.
#
# Usage: sbatch_checks_test.sh DCA_MASTER SOURCE_DIR WORK_DIR
set -euo pipefail

master=$1
src=$2
work=$3/sbatch-checks-test
script=$src/slurm/dca.sbatch
build_dir=$(dirname "$(dirname "$master")")
failures=0
checks=0

rm -rf "$work"
mkdir -p "$work/bin" "$work/local"

# A `stat` that says every file system is NFS (as `stat -f -c %T` prints it), otherwise the real one.
real_stat=$(command -v stat)
cat >"$work/bin/stat" <<EOF
#!/usr/bin/env bash
if [ "\${1:-}" = -f ]; then echo nfs; else exec $real_stat "\$@"; fi
EOF
chmod +x "$work/bin/stat"

# expect NAME WANT_TEXT [VAR=VALUE...]: runs the script with those variables and checks exit
# code 2, the text in its output and that no database was made.
expect_refusal() {
  local name=$1 want=$2 rc=0
  shift 2
  checks=$((checks + 1))
  (cd "$work" && env -u SLURM_JOB_ID DCA_BIN="$build_dir" DCA_CONFIG="$src/configs/demo.json" \
    DCA_DB="$work/runs/$name.db" DCA_LOCAL_DIR="$work/local" SLURM_JOB_ID=4242 "$@" \
    bash "$script") >"$work/$name.out" 2>&1 || rc=$?
  if [ "$rc" -ne 2 ]; then
    echo "FAIL $name: exit code $rc, want 2"
    failures=$((failures + 1))
  elif ! grep -qF -- "$want" "$work/$name.out"; then
    echo "FAIL $name: output lacks '$want'"
    failures=$((failures + 1))
  elif [ -e "$work/runs/$name.db" ]; then
    echo "FAIL $name: a database was made"
    failures=$((failures + 1))
  else
    echo "ok   $name: $(grep -m1 error: "$work/$name.out" | sed 's/.*error: //' | cut -c1-110)"
    return 0
  fi
  sed 's/^/     | /' "$work/$name.out"
}

checks=$((checks + 1))
rc=0
(env -u SLURM_JOB_ID bash "$script") >"$work/outside.out" 2>&1 || rc=$?
if [ "$rc" -eq 2 ] && grep -q "submit this script with sbatch" "$work/outside.out"; then
  echo "ok   outside Slurm: refused"
else
  echo "FAIL outside Slurm: exit code $rc"
  failures=$((failures + 1))
fi

expect_refusal nfs "network file systems do not provide" PATH="$work/bin:$PATH"
expect_refusal nfs-mentions-staging "DCA_DB_STAGE=yes" PATH="$work/bin:$PATH"
expect_refusal staging-to-nfs "not node-local storage" PATH="$work/bin:$PATH" DCA_DB_STAGE=yes
expect_refusal bad-mode "DCA_ON_TIME_LIMIT must be resubmit, requeue or stop" DCA_ON_TIME_LIMIT=later
expect_refusal bad-stage "DCA_DB_STAGE must be yes or no" DCA_DB_STAGE=maybe
expect_refusal bad-link "DCA_LINK must be auto or network" DCA_LINK=udp
expect_refusal bad-drain "DCA_DRAIN_S must be whole seconds" DCA_DRAIN_S=1m
expect_refusal bad-serve "DCA_SERVE must be a port number" DCA_SERVE=8080x
expect_refusal bad-lock-wait "DCA_LOCK_WAIT_S must be whole seconds" DCA_LOCK_WAIT_S=-5
expect_refusal bad-connect-timeout "DCA_CONNECT_TIMEOUT_S must be whole seconds above 0" DCA_CONNECT_TIMEOUT_S=0
expect_refusal missing-config "config $work/nope.json not found" DCA_CONFIG="$work/nope.json"
expect_refusal missing-binaries "holds no executable dca-master" DCA_BIN="$work/bin"
expect_refusal bad-container-engine "DCA_CONTAINER must start with podman, docker, apptainer, singularity or ch-run" \
  DCA_CONTAINER="enroot start dca"
expect_refusal container-without-image "DCA_CONTAINER must end in the image" DCA_CONTAINER="podman run"
expect_refusal ch-run-without-image "DCA_CONTAINER must end in the image" DCA_CONTAINER="ch-run"

# Lint the shell scripts when shellcheck is there (scripts/install-deps.sh installs it).
if command -v shellcheck >/dev/null; then
  checks=$((checks + 1))
  if shellcheck "$script" "$src/scripts/"*.sh "$src/docker/base-image.sh" "$src/tests/slurm/"*.sh \
    "$src/tests/docker/"*.sh; then
    echo "ok   shellcheck: clean"
  else
    echo "FAIL shellcheck"
    failures=$((failures + 1))
  fi
else
  echo "note shellcheck not installed: lint not run"
fi

echo "$((checks - failures)) passed, $failures failed"
[ "$failures" -eq 0 ]
