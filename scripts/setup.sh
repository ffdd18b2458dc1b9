#!/usr/bin/env bash
# Install the Debian / Raspberry Pi OS packages needsbot needs.
#   bash scripts/setup.sh train   what `make train` needs (compiler, venv)
#   bash scripts/setup.sh test    everything `make test` needs
# Package lists live in scripts/apt/<area>.txt, one package per line, so
# each area names its own.  Runs apt-get as root, or through sudo.
set -euo pipefail
cd "$(dirname "$0")/apt"
purpose=${1:-test}
case "$purpose" in
  train) lists=(train.txt) ;;
  test) lists=(*.txt) ;;
  *) echo "usage: $0 train|test" >&2; exit 2 ;;
esac
wanted=$(cat "${lists[@]}" | sed 's/#.*//' | tr -s ' \t' '\n' | grep -v '^$' | sort -u)
# Foreign-architecture packages (name:arm64) need the architecture enabled.
host_arch=$(dpkg --print-architecture)
need_arches=$(printf '%s\n' $wanted | grep -o ':[a-z0-9]*$' | tr -d : | sort -u | grep -vx "$host_arch" || true)
missing=()
for p in $wanted; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${purpose} packages present"
  exit 0
fi
SUDO=
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null || { echo "setup: need root or sudo to install: ${missing[*]}" >&2; exit 1; }
  SUDO=sudo
fi
for a in $need_arches; do
  dpkg --print-foreign-architectures | grep -qx "$a" || $SUDO dpkg --add-architecture "$a"
done
echo "setup: installing ${missing[*]}"
$SUDO apt-get update -q
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
