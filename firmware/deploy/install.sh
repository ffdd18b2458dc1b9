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
#   STATEDIR    /var/lib/needsbot   policy, task settings, checkpoints (under
#                                   /var/lib: the unit's StateDirectory=)
#   UNITDIR     /etc/systemd/system
#   SYSUSERSDIR /etc/sysusers.d     the service user's sysusers.d file
#   SYSUSERS    systemd-sysusers    creates the user (with --root=DESTDIR
#                                   when staging); set empty to skip
#   I2C_DEV     [bus] i2c of the installed needsbot.ini when a /dev path,
#               else /dev/i2c-1     the one device the unit may open
#   SYSTEMCTL   systemctl           set empty to skip daemon-reload/enable/restart
#
# The service runs as the system user needsbot (group needsbot, and i2c
# for the bus), never root; its state folder belongs to it, the configs
# stay root's and world-readable.
set -euo pipefail
bundle=${1:?usage: install.sh BUNDLE_DIR}
DESTDIR=${DESTDIR:-}
PREFIX=${PREFIX:-/usr/local}
SYSCONFDIR=${SYSCONFDIR:-/etc/needsbot}
STATEDIR=${STATEDIR:-/var/lib/needsbot}
UNITDIR=${UNITDIR:-/etc/systemd/system}
SYSUSERSDIR=${SYSUSERSDIR:-/etc/sysusers.d}
SYSUSERS=${SYSUSERS-systemd-sysusers}
SYSTEMCTL=${SYSTEMCTL-systemctl}
user=needsbot

say() { echo "install: $*"; }

case "$STATEDIR" in
  /var/lib/?*) ;;
  *) echo "install: STATEDIR=$STATEDIR: must be under /var/lib (the unit's StateDirectory=)" >&2; exit 2 ;;
esac

# The service user first, so the state folder can be given to it.
install -d "$DESTDIR$SYSUSERSDIR"
install -m 0644 "$bundle/needsbot.sysusers" "$DESTDIR$SYSUSERSDIR/needsbot.conf"
if [ -n "$SYSUSERS" ]; then
  if [ -n "$DESTDIR" ] && [ "$(id -u)" != 0 ] && grep -q "^$user:" "$DESTDIR/etc/passwd" 2>/dev/null; then
    # a user's staged root made before: sysusers cannot reopen its own
    # mode-0000 shadow files without root, and has nothing to add
    say "service user $user already in $DESTDIR/etc/passwd"
  elif [ -n "$DESTDIR" ]; then
    $SYSUSERS --root="$DESTDIR" "$DESTDIR$SYSUSERSDIR/needsbot.conf"
  else
    $SYSUSERS "$SYSUSERSDIR/needsbot.conf"
  fi
fi
ids=$(awk -F: -v u="$user" '$1 == u {print $3 ":" $4}' "$DESTDIR/etc/passwd" 2>/dev/null || true)
if [ -n "$ids" ]; then
  say "service user $user (uid:gid $ids), groups: $(awk -F: -v u="$user" '$1 == u || $4 ~ "(^|,)" u "(,|$)" {printf "%s%s", s, $1; s=","}' "$DESTDIR/etc/group")"
else
  say "no user $user in $DESTDIR/etc/passwd (SYSUSERS empty?): the state folder stays root's until systemd hands it over at the first start"
fi

install -d "$DESTDIR$PREFIX/bin" "$DESTDIR$SYSCONFDIR" "$DESTDIR$UNITDIR"
install -d -m 0750 "$DESTDIR$STATEDIR"
install -m 0755 "$bundle/needsbotd" "$DESTDIR$PREFIX/bin/needsbotd"
say "binary -> $DESTDIR$PREFIX/bin/needsbotd"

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

# The state folder and what is in it belong to the service (it writes the
# checkpoints there); systemd would hand it over at start too.
if [ -n "$ids" ]; then
  if [ "$(id -u)" = 0 ]; then
    chown -R "$ids" "$DESTDIR$STATEDIR"
    say "state folder $STATEDIR owned by $user"
  else
    say "not root: $STATEDIR left to systemd (StateDirectory= gives it to $user at start)"
  fi
fi

# The one I2C device the service may open: the configured bus.
if [ -z "${I2C_DEV:-}" ]; then
  I2C_DEV=$(sed -n 's/^[[:space:]]*i2c[[:space:]]*=[[:space:]]*\([^[:space:];]*\).*/\1/p' \
            "$DESTDIR$SYSCONFDIR/needsbot.ini" | tail -n 1)
  case "$I2C_DEV" in /dev/*) ;; *) I2C_DEV=/dev/i2c-1 ;; esac
fi
sed -e "s|@BINDIR@|$PREFIX/bin|g" -e "s|@SYSCONFDIR@|$SYSCONFDIR|g" \
    -e "s|@STATEDIR@|$STATEDIR|g" -e "s|@STATEDIR_NAME@|${STATEDIR#/var/lib/}|g" \
    -e "s|@I2C_DEV@|$I2C_DEV|g" "$bundle/needsbot.service.in" \
    > "$DESTDIR$UNITDIR/needsbot.service"
chmod 0644 "$DESTDIR$UNITDIR/needsbot.service"
say "unit -> $DESTDIR$UNITDIR/needsbot.service (user $user, device $I2C_DEV)"

if [ -n "$SYSTEMCTL" ]; then
  $SYSTEMCTL daemon-reload
  $SYSTEMCTL enable needsbot.service
  $SYSTEMCTL restart needsbot.service
  say "service enabled and restarted (journalctl -u needsbot -f)"
fi
