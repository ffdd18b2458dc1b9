#!/usr/bin/env bash
# make flash: copy a cross-built needsbot to a Pi and install it there.
#
#   flash.sh USER@HOST BINARY [POLICY]
#
# Environment: SSH (ssh), SCP (scp), SUDO (sudo; empty when logged in as
# root), REMOTE_TMP (/tmp/needsbot-flash), REMOTE_ENV (extra VAR=value for
# install.sh on the Pi, e.g. DESTDIR=... for a staged install).
set -euo pipefail
target=${1:?usage: flash.sh USER@HOST BINARY [POLICY]}
bin=${2:?binary}
policy=${3:-}
SSH=${SSH:-ssh}
SCP=${SCP:-scp}
SUDO=${SUDO-sudo}
REMOTE_TMP=${REMOTE_TMP:-/tmp/needsbot-flash}
REMOTE_ENV=${REMOTE_ENV:-}
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
stage="$root/build/firmware/flash-bundle"
bash "$here/bundle.sh" "$stage" "$bin" "$policy"
echo "flash: copying to $target:$REMOTE_TMP"
$SSH "$target" "rm -rf '$REMOTE_TMP' && mkdir -p '$REMOTE_TMP'"
$SCP -r "$stage/." "$target:$REMOTE_TMP/"
echo "flash: installing on $target"
$SSH "$target" "$SUDO env $REMOTE_ENV bash '$REMOTE_TMP/install.sh' '$REMOTE_TMP'"
echo "flash: done; logs: $SSH $target journalctl -u needsbot -f"
