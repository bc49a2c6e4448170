#!/bin/sh
# Installs the Debian packages whose probe fails; the one place the build
# calls apt-get (make system-deps, test-deps, chromium, arm-toolchain, clang).
#
#   tools/apt-install.sh PACKAGE:PROBE ...
#
# PROBE is a command name (found on PATH), an absolute file path (exists),
# or py:MODULE (importable by $PYTHON, default python3).
#
# As root, apt-get runs directly.  Otherwise through sudo: a terminal user
# may be asked for the password, but without a terminal (CI, an IDE) sudo -n
# fails at once instead of hanging on a prompt nobody can answer.  When
# neither works the exact install line is printed and the exit status is 1,
# so make stops there rather than at a compiler error later.
set -u

python=${PYTHON:-python3}
missing=""
for arg in "$@"; do
  package=${arg%%:*}
  probe=${arg#*:}
  case $probe in
    py:*) "$python" -c "import ${probe#py:}" >/dev/null 2>&1 && continue ;;
    /*) [ -e "$probe" ] && continue ;;
    *) command -v "$probe" >/dev/null 2>&1 && continue ;;
  esac
  case " $missing " in *" $package "*) ;; *) missing="$missing $package" ;; esac
done
missing=${missing# }
[ -z "$missing" ] && exit 0

echo "botlab: installing Debian packages: $missing"
# shellcheck disable=SC2086  # one word per package
if [ "$(id -u)" = 0 ]; then
  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $missing && exit 0
  echo "botlab: apt-get failed; run: apt-get install -y $missing" >&2
  exit 1
fi
if ! command -v sudo >/dev/null 2>&1; then
  echo "botlab: not root and no sudo; as root run: apt-get install -y $missing" >&2
  exit 1
fi
if [ -t 0 ]; then sudo_cmd="sudo"; else sudo_cmd="sudo -n"; fi
if $sudo_cmd apt-get update -qq && \
   $sudo_cmd DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $missing; then
  exit 0
fi
echo "botlab: could not install with sudo; run: sudo apt-get install -y $missing" >&2
exit 1
