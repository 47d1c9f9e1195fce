#!/usr/bin/env bash
# `.ci/run` of a clean clone on a fresh Debian 12, made in a chroot on this machine: what a new CI
# machine does (Debian packages, .venv, build, `make test`, `make test-long`), timed, without a
# new VM. Root only; needs debootstrap (installed if missing) and the Debian mirror and PyPI.
#
#   sudo tools/fresh_machine_ci.sh [WORKDIR]      (default /tmp/fresh-machine; log: WORKDIR/ci.log)
#
# The chroot starts as `debootstrap --variant=minbase bookworm` plus what a CI machine has before
# it runs anything: git, make and CA certificates (installed untimed), this machine's /etc/hosts
# (Open MPI and YADE resolve the host name; without it every MPI start waits about 5 s) and its pip
# configuration. The clone is of this repository's HEAD. The chroot shares this machine's network,
# CPU and disk, so run it on an otherwise quiet machine (docs/validation/test-time.md).
set -euo pipefail
[ "$(id -u)" = 0 ] || { echo "fresh_machine_ci.sh: run as root (chroot, mount)" >&2; exit 2; }
repo=$(git -C "$(dirname "$0")/.." rev-parse --show-toplevel)
work=${1:-/tmp/fresh-machine}
base=$work/base
root=$work/root
mirror=$(awk '/^URIs:/{print $2; exit}' /etc/apt/sources.list.d/debian.sources 2>/dev/null || true)
mirror=${mirror:-http://deb.debian.org/debian}
mkdir -p "$work"
if [ ! -x "$base/bin/bash" ]; then
  command -v debootstrap >/dev/null || { apt-get update -qq; apt-get install -y -qq debootstrap >/dev/null; }
  echo "fresh_machine_ci: debootstrap bookworm (minbase) into $base" >&2
  debootstrap --variant=minbase bookworm "$base" "$mirror" > "$work/debootstrap.log"
  printf 'deb %s bookworm main\ndeb %s bookworm-updates main\ndeb http://deb.debian.org/debian-security bookworm-security main\n' \
    "$mirror" "$mirror" > "$base/etc/apt/sources.list"
fi
rm -rf "$root"
cp -a "$base" "$root"
cp /etc/resolv.conf /etc/hosts "$root/etc/"
mounted=()
mnt() { mount "$@"; mounted=("${@: -1}" "${mounted[@]}"); }
cleanup() { for m in "${mounted[@]}"; do umount "$m" 2>/dev/null || umount -l "$m"; done; }
trap cleanup EXIT
mnt -t proc proc "$root/proc"
mnt -t sysfs sysfs "$root/sys"
mnt --bind /dev "$root/dev"
mnt -t devpts -o newinstance,ptmxmode=0666 devpts "$root/dev/pts"
mnt -t tmpfs tmpfs "$root/dev/shm"
mkdir -p "$root/src"
mnt --bind "$repo" "$root/src"
chroot "$root" /bin/bash -c 'apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends git make ca-certificates >/dev/null'
cp /etc/ssl/certs/ca-certificates.crt "$root/etc/ssl/certs/ca-certificates.crt"   # a TLS proxy's CA, if any
[ -f /etc/pip.conf ] && cp /etc/pip.conf "$root/etc/pip.conf"
chroot "$root" /bin/bash -c 'git config --global --add safe.directory "*" && mkdir -p /work && git clone -q /src /work/main'
log=$work/ci.log
echo "fresh_machine_ci: .ci/run in $root/work/main (log: $log)" >&2
start=$(date +%s)
set +e
chroot "$root" /usr/bin/env -i HOME=/root LANG=C.UTF-8 PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin \
  SSL_CERT_FILE=/etc/ssl/certs/ca-certificates.crt PIP_CERT=/etc/ssl/certs/ca-certificates.crt \
  /bin/bash -c 'cd /work/main && git log --oneline -1 && grep -m1 "model name" /proc/cpuinfo && .ci/run' > "$log" 2>&1
rc=$?
set -e
echo "fresh_machine_ci: .ci/run exit $rc, $(( $(date +%s) - start )) s in all" | tee -a "$log" >&2
exit $rc
