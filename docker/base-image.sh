#!/usr/bin/env bash
# Makes the Debian 12 image docker/Dockerfile starts from, on a machine that reaches Debian's
# mirror but no image registry (docs/docker.md#the-base-image). mmdebstrap builds a minbase
# bookworm as Docker Hub's debian:bookworm-slim is made: /usr merged by symlinks as debootstrap
# does (else apt picks the usrmerge package, which brings perl), no manuals, documentation or
# translations (in this image and in whatever is installed on it later). Podman imports it as
# localhost/debian:bookworm-slim. Podman looks a short name up in local storage before any
# registry, and a local image's short name is its name without "localhost/", so the Dockerfile's
# `FROM debian:bookworm-slim` finds it as it is. Does nothing when that image exists already.
#
#   docker/base-image.sh            make localhost/debian:bookworm-slim unless it exists
#   docker/base-image.sh --force    make it again (a newer point release, say)
#
# Takes about two minutes.
# Exit codes: 0 the image exists; 1 it could not be made (the message says why).
set -euo pipefail

image=localhost/debian:bookworm-slim

die() {
  echo "base-image: $*" >&2
  exit 1
}

case "${1:-}" in
  "") ;;
  --force) force=yes ;;
  *) die "unknown argument '$1' (expected nothing or --force)" ;;
esac

command -v podman >/dev/null || die "no podman: apt-get install podman"
if [ "${force:-no}" = no ] && podman image exists "$image"; then
  exit 0
fi
command -v mmdebstrap >/dev/null || die "no mmdebstrap: apt-get install mmdebstrap"

# The path filters of the official slim images (debuerreotype's "slimify"). mmdebstrap also
# writes them to the image's /etc/dpkg/dpkg.cfg.d/, so packages the Dockerfile installs obey them.
slim=(
  '--dpkgopt=path-exclude=/usr/share/doc/*' '--dpkgopt=path-include=/usr/share/doc/*/copyright'
  '--dpkgopt=path-exclude=/usr/share/man/*' '--dpkgopt=path-exclude=/usr/share/info/*'
  '--dpkgopt=path-exclude=/usr/share/groff/*' '--dpkgopt=path-exclude=/usr/share/lintian/*'
  '--dpkgopt=path-exclude=/usr/share/linda/*' '--dpkgopt=path-exclude=/usr/share/locale/*'
  '--dpkgopt=path-include=/usr/share/locale/locale.alias'
)

echo "base-image: making $image with mmdebstrap (Debian 12 bookworm, minbase, slim)"
tarball=$(mktemp "${TMPDIR:-/tmp}/bookworm-slim.XXXXXX.tar")
log=$(mktemp "${TMPDIR:-/tmp}/bookworm-slim.XXXXXX.log")
trap 'rm -f -- "$tarball" "$log"' EXIT
if ! mmdebstrap --variant=minbase --hook-dir=/usr/share/mmdebstrap/hooks/merged-usr "${slim[@]}" \
  bookworm "$tarball" >"$log" 2>&1; then
  tail -n 20 "$log" >&2
  die "mmdebstrap failed (is Debian's mirror reachable?)"
fi
podman import --quiet --change 'CMD ["bash"]' "$tarball" "$image" >/dev/null ||
  die "podman import of $tarball failed"
echo "base-image: made $image (Debian $(tar -xOf "$tarball" ./etc/debian_version))"
