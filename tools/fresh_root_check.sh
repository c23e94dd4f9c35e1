#!/usr/bin/env bash
# The strong proof that `make test` passes on a fresh Debian 12 machine (`make fresh-check`; on
# demand, NOT part of `make test`; 20-40 minutes on 2 cores).
#
#   1. mmdebstrap builds a fresh Debian 12 (bookworm) root from Debian's packages: variant apt
#      (Essential packages + apt, like a minimal container image) plus what the README asks a user
#      to install by hand first: make, git, ca-certificates. mmdebstrap picks Debian's mirror from
#      the suite name; nothing of this machine's apt or pip configuration goes in.
#   2. a fresh `git clone` of this repository's HEAD (committed work only) goes into the root.
#   3. inside (chroot, /proc /sys /dev /dev/pts /dev/shm mounted, a clean environment):
#      `make test`, which runs `make setup` first, as on a fresh machine.
#   Everything is unmounted and removed on exit (trap), also on failure or Ctrl-C.
#
# Usage (root): bash tools/fresh_root_check.sh [--keep]   (--keep: leave the root for inspection)
# Closing line: "fresh-check: make test in a fresh Debian 12 root: <its closing line> (exit N)".
set -euo pipefail
# the whole script is one function, read before it runs: editing this file during a run is safe
main() {
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
keep=0
[ "${1:-}" = "--keep" ] && keep=1
suite=bookworm

if [ "$(id -u)" != 0 ]; then
  echo "fresh-check: needs root (mmdebstrap, chroot, mounts)" >&2
  exit 2
fi
if ! command -v mmdebstrap >/dev/null || ! command -v mount >/dev/null; then
  echo "fresh-check: installing mmdebstrap and mount (Debian packages)"
  export DEBIAN_FRONTEND=noninteractive
  apt-get install -y -qq --no-install-recommends mmdebstrap mount >/dev/null 2>&1 \
    || { apt-get update -qq && apt-get install -y -qq --no-install-recommends mmdebstrap mount >/dev/null; }
fi

work="$(mktemp -d /var/tmp/tt-fresh.XXXXXX)"
rootfs="$work/root"
mounts=()
cleanup() {
  local rc=$? i
  for ((i = ${#mounts[@]} - 1; i >= 0; i--)); do
    umount "${mounts[i]}" 2>/dev/null || umount -l "${mounts[i]}" 2>/dev/null || true
  done
  if [ "$keep" = 1 ]; then
    echo "fresh-check: root kept at $rootfs (remove with: rm -rf --one-file-system $work)"
  else
    # never follow a mount left behind into the host: --one-file-system
    rm -rf --one-file-system "$work" 2>/dev/null || true
  fi
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

echo "fresh-check: building a fresh Debian 12 root in $rootfs (mmdebstrap, variant apt)"
t0=$(date +%s)
mmdebstrap --quiet --variant=apt --include=make,git,ca-certificates "$suite" "$rootfs" \
  > "$work/mmdebstrap.log" 2>&1 || { tail -30 "$work/mmdebstrap.log"; exit 1; }
echo "fresh-check: root built in $(( $(date +%s) - t0 )) s"

# the repository: a fresh clone of HEAD, so only committed files go in (no .venv, no .ws)
git clone --quiet --no-local "$repo" "$rootfs/root/trajectory_tracking"
echo "fresh-check: cloned $(git -C "$repo" rev-parse --short HEAD) into /root/trajectory_tracking"

mnt() {  # mnt TYPE_OR_bind SOURCE TARGET [OPTIONS]
  mkdir -p "$3"
  if [ "$1" = bind ]; then mount --bind "$2" "$3"; else mount -t "$1" ${4:+-o "$4"} "$2" "$3"; fi
  mounts+=("$3")
}
mnt proc proc "$rootfs/proc"
mnt sysfs sysfs "$rootfs/sys" ro
mnt bind /dev "$rootfs/dev"
mnt devpts devpts "$rootfs/dev/pts" newinstance,ptmxmode=0666
mnt tmpfs tmpfs "$rootfs/dev/shm" mode=1777
mnt tmpfs tmpfs "$rootfs/tmp" mode=1777
# /etc/hosts as the Debian installer writes it (localhost, and this host's name on 127.0.1.1);
# mmdebstrap leaves none, and ROS needs both: master URIs name localhost, nodes their host name
# (the chroot shares this machine's host name)
[ -s "$rootfs/etc/hosts" ] || printf '127.0.0.1\tlocalhost\n127.0.1.1\t%s\n::1\t\tlocalhost ip6-localhost ip6-loopback\n' \
  "$(hostname 2>/dev/null || cat /proc/sys/kernel/hostname)" > "$rootfs/etc/hosts"
# name resolution for apt and pip inside (the host's resolver, copied at run time)
cp -L /etc/resolv.conf "$rootfs/etc/resolv.conf" 2>/dev/null || true
# a network that intercepts TLS needs the CAs the host trusts locally: copied at run time (never
# into the repository); pip (Debian's) reads the system store
if compgen -G "/usr/local/share/ca-certificates/*.crt" >/dev/null; then
  cp /usr/local/share/ca-certificates/*.crt "$rootfs/usr/local/share/ca-certificates/"
  chroot "$rootfs" update-ca-certificates >/dev/null 2>&1 || true
fi

echo "fresh-check: make test inside (log $work/make_test.log; tail follows at the end)"
t1=$(date +%s)
set +e
env -i PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin HOME=/root LANG=C.UTF-8 \
  TERM=dumb CI=true chroot "$rootfs" /bin/bash -c 'cd /root/trajectory_tracking && make test' \
  > "$work/make_test.log" 2>&1 < /dev/null
rc=$?
set -e
tail -40 "$work/make_test.log"
cp "$work/make_test.log" /var/tmp/tt-fresh-make-test.log
closing="$(grep -E '^make test: [0-9]+ passed, [0-9]+ failed' "$work/make_test.log" | tail -1 || true)"
echo "fresh-check: full log /var/tmp/tt-fresh-make-test.log; make test took $(( $(date +%s) - t1 )) s"
echo "fresh-check: make test in a fresh Debian 12 root: ${closing:-no closing line} (exit $rc)"
exit "$rc"
}
main "$@"
