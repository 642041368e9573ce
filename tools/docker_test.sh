#!/usr/bin/env bash
# make docker-test: build docker/Dockerfile with podman on a Debian base made here, and let
# the build's check stage run the demo inside the image (docs/container.md).
#   tools/docker_test.sh [IMAGE_TAG]        (default: localhost/pt_control:test)
# Needs root, podman and debootstrap (apt-get install podman debootstrap) and the network
# (Debian's archive, PyPI).  The base, `debootstrap --variant=minbase` of Debian 12, is made
# once per recipe and cached as a tarball in $PT_DOCKER_CACHE (default
# ${XDG_CACHE_HOME:-~/.cache}/pt_control); podman's own layer cache makes a second build quick.
# Exit 0 only when the image built and the demo in it passed (its verdict is printed last).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
tag=${1:-localhost/pt_control:test}
cache=${PT_DOCKER_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/pt_control}
mirror=${PT_DEBIAN_MIRROR:-http://deb.debian.org/debian}

# The base's recipe; its hash names the cached tarball and the base image, so a changed
# recipe makes a new base.  Debian 12 as debian:bookworm has it, plus the CA certificates:
# the build mounts the host's /etc/ssl/certs read-only, where installing them would fail.
# (python3 comes from the Dockerfile's apt step, as on debian:bookworm: measured 28 s there
# against 67 s more for debootstrap.)
recipe=(debootstrap --variant=minbase --include=ca-certificates bookworm)
# The mount point of the host's ROS domain locks (see the build below), made here as
# pt_ros_common.domain makes it (mode 1777): a mount point podman made would be root's 0755.
locks_in_image=tmp/ros_domain_locks
key=$(printf '%s\n' "${recipe[*]}" "$locks_in_image 1777" | sha256sum | cut -c1-12)
base=localhost/pt_control-base:$key

for tool in podman debootstrap; do
  command -v "$tool" >/dev/null || { echo "docker-test: $tool is missing: apt-get install podman debootstrap" >&2; exit 2; }
done
[ "$(id -u)" = 0 ] || { echo "docker-test: debootstrap and podman's chroot build need root" >&2; exit 2; }

t0=$SECONDS
if podman image exists "$base"; then
  echo "docker-test: base $base (in podman's storage)"
else
  tarball=$cache/base-$key.tar
  if [ ! -f "$tarball" ]; then
    echo "docker-test: making the base: ${recipe[*]} ($mirror)"
    mkdir -p "$cache"
    rootfs=$(mktemp -d "$cache/rootfs.XXXXXX")
    # --one-file-system: never into a /proc or /sys that a failed debootstrap left mounted
    trap 'rm -rf --one-file-system "$rootfs"' EXIT
    "${recipe[@]}" "$rootfs" "$mirror" > "$cache/debootstrap.log" 2>&1 \
      || { tail -20 "$cache/debootstrap.log" >&2; exit 1; }
    rm -rf "$rootfs"/var/cache/apt/archives/*.deb "$rootfs"/var/lib/apt/lists/*
    mkdir -m 1777 "$rootfs/$locks_in_image"
    tar -C "$rootfs" -cf "$tarball.$$" . && mv "$tarball.$$" "$tarball"
    rm -rf --one-file-system "$rootfs"; trap - EXIT
  fi
  echo "docker-test: importing $tarball as $base"
  podman import "$tarball" "$base" >/dev/null
fi
echo "docker-test: base ready in $((SECONDS - t0)) s"

# Build options of this test, not lines of the Dockerfile: the host's CA bundle for pip
# (a proxy's certificate), and the host's ROS domain locks: a chroot build shares the host's
# network, so the demo in it must reserve its domain with the same locks as every demo and
# test on this machine (pt_ros_common.domain).
locks=${PT_DOMAIN_LOCK_DIR:-/tmp/ros_domain_locks}
[ -d "$locks" ] || { mkdir -p "$locks" && chmod 1777 "$locks"; }
mounts=(--volume "$locks:/$locks_in_image")
[ -d /etc/ssl/certs ] && mounts+=(--volume /etc/ssl/certs:/etc/ssl/certs:ro)
log=$(mktemp)
previous=$(podman image inspect --format '{{.Id}}' "$tag" 2>/dev/null || true)
t1=$SECONDS
set +e
podman build --isolation chroot -f "$root/docker/Dockerfile" -t "$tag" \
  --build-arg BASE_IMAGE="$base" --build-arg CHECK_ID="$(date +%s.%N)" \
  "${mounts[@]}" "$root" 2>&1 | tee "$log"
rc=${PIPESTATUS[0]}
set -e
echo "docker-test: podman build exited $rc after $((SECONDS - t1)) s (total $((SECONDS - t0)) s)"
grep '^check: ' "$log" | sed 's/^/docker-test: /' || true
verdict=$(grep -c '^check: PASS: demo ' "$log" || true)
rm -f "$log"
if [ "$rc" -ne 0 ] || [ "$verdict" -ne 1 ]; then
  echo "docker-test: FAIL: the image did not build, or its demo did not pass" >&2
  exit 1
fi
# the image this tag named before (its layers below the check's report are shared)
if [ -n "$previous" ] && [ "$previous" != "$(podman image inspect --format '{{.Id}}' "$tag")" ]; then
  podman rmi "$previous" >/dev/null 2>&1 || true
fi
echo "docker-test: PASS: $tag built, and the demo in it recorded every sample of pt_core's simulation"
