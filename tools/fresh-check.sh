#!/usr/bin/env bash
# make fresh-check: the README's two commands, `make run` and `make test`, in a
# clean Debian bookworm root made by debootstrap, on a clean clone of HEAD (the
# committed state only), as root with a minimal environment.  What a new
# contributor's machine, or CI's, does from nothing (docs/reliability.md,
# "Fresh-machine check").  Never part of `make test`: it takes 15-30 minutes.
#
#   sudo tools/fresh-check.sh          (or: sudo make fresh-check)
#
# build/fresh/bookworm-base.tar   the bare root, debootstrapped once and kept, so a
#                                 rerun downloads nothing for it (delete it to refresh)
# build/fresh/root                each check starts from a fresh copy of that tarball
# build/fresh/{run,test}.log      each command's output (also printed)
#
# The root reaches the network as this machine does: its Debian mirror is the one
# this machine's apt sources name (FRESH_MIRROR overrides it), its resolv.conf,
# hosts, apt proxy settings, pip configuration and CA bundle are copied from here,
# and the network variables (http_proxy ..., PIP_INDEX_URL ...) are passed on.
# Nothing else of the host's environment goes in.  /proc, /sys (read-only), a /dev of
# its own (a tmpfs with the usual devices), /dev/pts (a bind of the host's) and
# /dev/shm are mounted inside while it runs and unmounted on any exit (a trap:
# failure, Ctrl-C, SIGTERM); processes left running inside the root are ended first.
#
# Exit status: 0 when both commands passed, 1 when one failed or the check could not
# run, 130 / 143 on SIGINT / SIGTERM.
set -euo pipefail

REPO=$(cd "$(dirname "$0")/.." && pwd -P)  # physical: compared with /proc/PID/root
FRESH=$REPO/build/fresh
BASE_TAR=$FRESH/bookworm-base.tar
CHROOT=$FRESH/root
SUITE=bookworm
VARIANT=minbase
# The README's commands presume make (the user types it) and nothing else; a clone
# presumes git, which runs here on the host side.
BASE_PACKAGES=make
CLONE=/root/botlab
CHROOT_PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin

say() { printf 'fresh-check: %s\n' "$*"; }
die() { printf 'fresh-check: %s\n' "$*" >&2; exit 1; }

# ---- unmounting, always ----------------------------------------------------------

# Mount points at or under $1, deepest first (from this process's mount table).
mounts_under() {
  awk -v top="$1" '$5 == top || index($5, top "/") == 1 { print $5 }' /proc/self/mountinfo | sort -r
}

# End the processes whose root is a root of ours (a test's server, a browser, make,
# debootstrap's dpkg): they keep the mounts busy.  Each is named by its pid, found
# through /proc/PID/root.
end_processes_inside() {
  local signal pid root
  for signal in TERM KILL; do
    local found=0
    for pid in /proc/[0-9]*; do
      root=$(readlink "$pid/root" 2>/dev/null) || continue
      if [ "${root#"$FRESH"/}" != "$root" ]; then
        kill "-$signal" "${pid#/proc/}" 2>/dev/null && found=1
      fi
    done
    [ "$found" = 0 ] && return 0
    sleep 2
  done
}

unmount_all() {
  [ -d "$FRESH" ] || return 0
  end_processes_inside
  local point
  for point in $(mounts_under "$FRESH"); do
    umount "$point" 2>/dev/null || umount -l "$point" || say "could not unmount $point"
  done
}

CHILD=""
ACTIVE=0  # 1 once this check holds build/fresh/lock: only then is build/fresh ours to unmount
cleanup() {
  local status=$?
  trap - EXIT INT TERM
  if [ -n "$CHILD" ]; then kill -TERM "$CHILD" 2>/dev/null || true; fi
  if [ "$ACTIVE" = 1 ]; then
    unmount_all
    if [ -n "$(mounts_under "$FRESH")" ]; then
      say "still mounted under $FRESH:"; mounts_under "$FRESH" >&2
      [ "$status" != 0 ] || status=1
    fi
  fi
  exit "$status"
}
trap cleanup EXIT
trap 'say "interrupted (SIGINT)"; exit 130' INT
trap 'say "terminated (SIGTERM)"; exit 143' TERM

# A command in the background, waited for: `wait` returns at once on a signal, so
# the trap runs now rather than when a 20-minute make has finished.
run_waited() {
  "$@" &
  CHILD=$!
  local status=0
  wait "$CHILD" || status=$?
  CHILD=""
  return "$status"
}

# ---- the host's network settings -------------------------------------------------

# The Debian mirror of this machine's apt sources serving suite $1 (bookworm or
# bookworm-security): deb822 .sources files and one-line .list files.
host_mirror() {
  local suite=$1 file
  for file in /etc/apt/sources.list.d/*.sources; do
    [ -f "$file" ] || continue
    awk -v suite="$suite" 'BEGIN { RS = ""; FS = "\n" }
      { uris = ""; suites = ""; types = ""; enabled = "yes"
        for (i = 1; i <= NF; i++) {
          line = $i; sub(/^[ \t]+/, "", line)
          if (line ~ /^#/) continue
          if (tolower(line) ~ /^uris:/) { sub(/^[^:]*:[ \t]*/, "", line); uris = line }
          else if (tolower(line) ~ /^suites:/) { sub(/^[^:]*:[ \t]*/, "", line); suites = " " line " " }
          else if (tolower(line) ~ /^types:/) { sub(/^[^:]*:[ \t]*/, "", line); types = " " line " " }
          else if (tolower(line) ~ /^enabled:/) { sub(/^[^:]*:[ \t]*/, "", line); enabled = tolower(line) }
        }
        if (enabled != "no" && types ~ / deb / && suites ~ (" " suite " ")) { split(uris, u, /[ \t]+/); print u[1]; exit }
      }' "$file"
  done
  for file in /etc/apt/sources.list /etc/apt/sources.list.d/*.list; do
    [ -f "$file" ] || continue
    sed -e 's/\[[^]]*\]//' "$file" | awk -v suite="$suite" '$1 == "deb" && $3 == suite { print $2; exit }'
  done
}

# The network variables a package client reads; nothing else of the host's environment.
NETWORK_VARS=(http_proxy https_proxy no_proxy HTTP_PROXY HTTPS_PROXY NO_PROXY all_proxy ALL_PROXY
              PIP_INDEX_URL PIP_EXTRA_INDEX_URL PIP_TRUSTED_HOST PIP_CERT PIP_DEFAULT_TIMEOUT PIP_RETRIES
              REQUESTS_CA_BUNDLE SSL_CERT_FILE)
network_env() {
  local name
  for name in "${NETWORK_VARS[@]}"; do
    if [ -n "${!name:-}" ]; then printf '%s=%s\n' "$name" "${!name}"; fi
  done
}

# A file of the host at the same path inside the root (following a symlink).
copy_in() {
  local source=$1
  [ -e "$source" ] || return 0
  mkdir -p "$CHROOT$(dirname "$source")"
  cp -L "$source" "$CHROOT$source"
}

# The CA bundle as a file and as single certificates in /usr/local/share, so that
# update-ca-certificates (run when a package pulls in ca-certificates) keeps any
# certificate this machine's bundle adds to Mozilla's.
copy_ca_bundle() {
  local bundle
  for bundle in /etc/ssl/certs/ca-certificates.crt ${PIP_CERT:-} ${REQUESTS_CA_BUNDLE:-} ${SSL_CERT_FILE:-} \
                $(sed -n 's/^[ \t]*cert[ \t]*=[ \t]*//p' /etc/pip.conf /etc/xdg/pip/pip.conf \
                  "$HOME/.pip/pip.conf" "$HOME/.config/pip/pip.conf" 2>/dev/null); do
    [ -f "$bundle" ] && copy_in "$bundle"
  done
  local split=$CHROOT/usr/local/share/ca-certificates/fresh-check-host
  mkdir -p "$split"
  awk -v out="$split" '/-----BEGIN CERTIFICATE-----/ { n++; file = sprintf("%s/host-%03d.crt", out, n) }
                       file { print > file } /-----END CERTIFICATE-----/ { close(file); file = "" }' \
      /etc/ssl/certs/ca-certificates.crt 2>/dev/null || true
}

configure_root() {
  local mirror=$1 security=$2
  copy_in /etc/resolv.conf
  copy_in /etc/hosts
  # apt: the host's Debian mirror (and its security mirror, where the host has one:
  # the day's Chromium comes from there), and its Acquire settings (proxy, dates).
  rm -f "$CHROOT/etc/apt/sources.list"
  {
    printf 'Types: deb\nURIs: %s\nSuites: %s %s-updates\nComponents: main\n' "$mirror" "$SUITE" "$SUITE"
    printf 'Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg\n'
    if [ -n "$security" ]; then
      printf '\nTypes: deb\nURIs: %s\nSuites: %s-security\nComponents: main\n' "$security" "$SUITE"
      printf 'Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg\n'
    fi
  } > "$CHROOT/etc/apt/sources.list.d/debian.sources"
  local conf
  for conf in /etc/apt/apt.conf /etc/apt/apt.conf.d/*; do
    [ -f "$conf" ] && grep -qi '^[[:space:]]*Acquire' "$conf" && copy_in "$conf"
  done
  # pip: the host's configuration files (index, certificate), at the root's HOME.
  copy_in /etc/pip.conf
  copy_in /etc/xdg/pip/pip.conf
  local user_conf
  for user_conf in .pip/pip.conf .config/pip/pip.conf; do
    if [ -f "$HOME/$user_conf" ]; then
      mkdir -p "$CHROOT/root/$(dirname "$user_conf")"
      cp -L "$HOME/$user_conf" "$CHROOT/root/$user_conf"
    fi
  done
  copy_ca_bundle
}

# /dev is a tmpfs of the root's own with the few devices a build and its tests use,
# not a bind of the host's: nothing inside (nor an `rm -rf build` outside while it
# runs) can reach the host's devices.
make_devices() {
  local dev=$CHROOT/dev name
  mknod -m 666 "$dev/null" c 1 3
  mknod -m 666 "$dev/zero" c 1 5
  mknod -m 666 "$dev/full" c 1 7
  mknod -m 666 "$dev/random" c 1 8
  mknod -m 666 "$dev/urandom" c 1 9
  mknod -m 666 "$dev/tty" c 5 0
  ln -s /proc/self/fd "$dev/fd"
  ln -s /proc/self/fd/0 "$dev/stdin"
  ln -s /proc/self/fd/1 "$dev/stdout"
  ln -s /proc/self/fd/2 "$dev/stderr"
  mknod -m 666 "$dev/ptmx" c 5 2
  mkdir -p "$dev/pts" "$dev/shm"
}

mount_root() {
  mount -t proc proc "$CHROOT/proc"
  mount -t sysfs -o ro sysfs "$CHROOT/sys"
  mount -t tmpfs -o mode=0755,nosuid,size=64m dev "$CHROOT/dev"
  make_devices
  # The host's ptys (the tests' serial links are ptys), as one machine has one set:
  # a devpts instance of its own would give names (/dev/pts/3) and device numbers
  # (136:3) that the host's processes, seen in the shared /proc, also hold.
  mount --bind /dev/pts "$CHROOT/dev/pts"
  # POSIX shared memory and semaphores (multiprocessing, Chromium).
  mount -t tmpfs -o mode=1777,nosuid,nodev shm "$CHROOT/dev/shm"
}

# ---- the check ---------------------------------------------------------------------

[ "$(id -u)" = 0 ] || die "needs root (debootstrap, chroot, mount): run sudo make fresh-check"
command -v git >/dev/null || die "needs git on this machine (to clone HEAD)"
git -C "$REPO" rev-parse --verify HEAD >/dev/null 2>&1 || die "$REPO has no commit to clone"
mkdir -p "$FRESH"
exec 9> "$FRESH/lock"
flock -n 9 || die "another fresh-check is running here (it holds $FRESH/lock)"
ACTIVE=1
unmount_all   # what an earlier check killed by SIGKILL may have left

MIRROR=${FRESH_MIRROR:-$(host_mirror "$SUITE" | head -n1)}
SECURITY=$(host_mirror "$SUITE-security" | head -n1)
[ -n "$MIRROR" ] || die "no Debian mirror for $SUITE in /etc/apt/sources.list*; set FRESH_MIRROR=URL"
COMMIT=$(git -C "$REPO" rev-parse --short HEAD)
if [ -n "$(git -C "$REPO" status --porcelain --untracked-files=no)" ]; then
  say "note: the work tree has uncommitted changes; they are not checked (a clone of HEAD $COMMIT is)"
fi
say "commit $COMMIT, Debian $SUITE ($VARIANT + $BASE_PACKAGES) from $MIRROR${SECURITY:+ and $SECURITY}"

T0=$(date +%s)
if [ ! -f "$BASE_TAR" ]; then
  "$REPO/tools/apt-install.sh" debootstrap:debootstrap
  # debootstrap fetches with wget: the proxy apt uses here, if any, for it too.
  if [ -z "${http_proxy:-}" ]; then
    eval "$(apt-config shell APT_HTTP_PROXY Acquire::http::Proxy)"
    if [ -n "${APT_HTTP_PROXY:-}" ]; then export http_proxy=$APT_HTTP_PROXY; fi
  fi
  staging=$FRESH/base-staging
  unmount_all
  rm -rf --one-file-system "$staging"
  say "debootstrap $SUITE into $staging"
  run_waited debootstrap --variant="$VARIANT" --include="$BASE_PACKAGES" "$SUITE" "$staging" "$MIRROR" \
    > "$FRESH/debootstrap.log" 2>&1 || { tail -n 30 "$FRESH/debootstrap.log"; die "debootstrap failed"; }
  unmount_all
  rm -rf "$staging/var/cache/apt/archives/"*.deb
  tar --numeric-owner -C "$staging" -cf "$BASE_TAR.tmp" .
  mv "$BASE_TAR.tmp" "$BASE_TAR"
  rm -rf --one-file-system "$staging"
  BASE_NOTE="debootstrapped"
else
  BASE_NOTE="from the cached $BASE_TAR"
fi

# Each check from the pristine base: nothing of an earlier check is left.
if [ -n "$(mounts_under "$CHROOT")" ]; then die "$CHROOT still has mounts; not removing it"; fi
rm -rf --one-file-system "$CHROOT"
mkdir -p "$CHROOT"
tar --numeric-owner -C "$CHROOT" -xf "$BASE_TAR"
configure_root "$MIRROR" "$SECURITY"
git clone --quiet --no-hardlinks "file://$REPO" "$CHROOT$CLONE"
git -C "$CHROOT$CLONE" remote remove origin   # nothing in the clone points back at the host
mount_root
T1=$(date +%s)
say "root ready in $((T1 - T0)) s ($BASE_NOTE)"

mapfile -t NET < <(network_env)
[ "${#NET[@]}" = 0 ] || say "network settings passed in: $(printf '%s ' "${NET[@]%%=*}")"

# One README command in the root: env -i, then only PATH, HOME, CI, LANG and the
# network settings; no terminal on stdin, as in CI.
inside() {
  chroot "$CHROOT" /usr/bin/env -i PATH="$CHROOT_PATH" HOME=/root CI=true LANG=C.UTF-8 "${NET[@]}" \
    /bin/sh -c "cd $CLONE && $1" < /dev/null 9>&-   # the lock's descriptor stays outside
}

logged() { inside "$1" 2>&1 | tee "$2"; }   # pipefail: the command's status, not tee's

declare -A STATUS SECONDS_TAKEN
for command in "make run" "make test"; do
  log=$FRESH/${command#make }.log
  say "== $command (output also in $log)"
  start=$(date +%s)
  status=0
  run_waited logged "$command" "$log" || status=$?
  SECONDS_TAKEN[$command]=$(($(date +%s) - start))
  STATUS[$command]=$status
done

say "summary (commit $COMMIT, Debian $SUITE $VARIANT):"
printf '  %-10s %-5s %6s s  %s\n' "root" "ready" "$((T1 - T0))" "$BASE_NOTE"
overall=0
for command in "make run" "make test"; do
  if [ "${STATUS[$command]}" = 0 ]; then verdict=PASS; else verdict=FAIL; overall=1; fi
  printf '  %-10s %-5s %6s s  exit %s, %s\n' "$command" "$verdict" "${SECONDS_TAKEN[$command]}" \
    "${STATUS[$command]}" "$FRESH/${command#make }.log"
done
if [ "$overall" = 0 ]; then say "PASS"; else say "FAIL"; fi
exit "$overall"
