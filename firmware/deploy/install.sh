#!/usr/bin/env bash
# Install needsbot from a bundle folder (made by bundle.sh; `make install`
# and `make flash` both end here).
#
#   install.sh BUNDLE_DIR
#
# Environment (all optional):
#   DESTDIR     stage everything under this root (tests, packaging)
#   PREFIX      /usr/local          binary goes to $PREFIX/bin
#   SYSCONFDIR  /etc/needsbot       configs (existing ones are kept; the new
#                                   version goes beside them as *.dist)
#   STATEDIR    /var/lib/needsbot   policy, task settings, checkpoints
#   UNITDIR     /etc/systemd/system
#   SYSTEMCTL   systemctl           set empty to skip daemon-reload/enable/restart
set -euo pipefail
bundle=${1:?usage: install.sh BUNDLE_DIR}
DESTDIR=${DESTDIR:-}
PREFIX=${PREFIX:-/usr/local}
SYSCONFDIR=${SYSCONFDIR:-/etc/needsbot}
STATEDIR=${STATEDIR:-/var/lib/needsbot}
UNITDIR=${UNITDIR:-/etc/systemd/system}
SYSTEMCTL=${SYSTEMCTL-systemctl}

say() { echo "install: $*"; }

install -d "$DESTDIR$PREFIX/bin" "$DESTDIR$SYSCONFDIR" "$DESTDIR$STATEDIR" "$DESTDIR$UNITDIR"
install -m 0755 "$bundle/needsbot" "$DESTDIR$PREFIX/bin/needsbot"
say "binary -> $DESTDIR$PREFIX/bin/needsbot"

# The robot description is the project's: always the new one.
install -m 0644 "$bundle/robot.ini" "$DESTDIR$SYSCONFDIR/robot.ini"
# Configs a person edits or a tool calibrated: never overwritten.
for f in needsbot.ini servo_calibration.ini imu.ini; do
  if [ -e "$DESTDIR$SYSCONFDIR/$f" ]; then
    install -m 0644 "$bundle/config/$f" "$DESTDIR$SYSCONFDIR/$f.dist"
    say "kept $SYSCONFDIR/$f (new default in $f.dist)"
  else
    install -m 0644 "$bundle/config/$f" "$DESTDIR$SYSCONFDIR/$f"
    say "config -> $DESTDIR$SYSCONFDIR/$f"
  fi
done

if [ -e "$bundle/policy.nlp" ]; then
  install -m 0644 "$bundle/policy.nlp" "$DESTDIR$STATEDIR/policy.nlp"
  say "policy -> $DESTDIR$STATEDIR/policy.nlp"
  if [ -e "$bundle/policy.ini" ]; then
    install -m 0644 "$bundle/policy.ini" "$DESTDIR$STATEDIR/policy.ini"
    say "task settings -> $DESTDIR$STATEDIR/policy.ini"
  fi
fi

sed -e "s|@BINDIR@|$PREFIX/bin|g" -e "s|@SYSCONFDIR@|$SYSCONFDIR|g" \
    -e "s|@STATEDIR@|$STATEDIR|g" "$bundle/needsbot.service.in" \
    > "$DESTDIR$UNITDIR/needsbot.service"
chmod 0644 "$DESTDIR$UNITDIR/needsbot.service"
say "unit -> $DESTDIR$UNITDIR/needsbot.service"

if [ -n "$SYSTEMCTL" ]; then
  $SYSTEMCTL daemon-reload
  $SYSTEMCTL enable needsbot.service
  $SYSTEMCTL restart needsbot.service
  say "service enabled and restarted (journalctl -u needsbot -f)"
fi
