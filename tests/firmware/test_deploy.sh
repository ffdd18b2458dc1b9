#!/usr/bin/env bash
# Deployment, for real, against stand-ins on this machine:
#   1. `make install DESTDIR=<root>`: the native install steps into a root
#      folder, systemctl replaced by a recorder;
#   2. `make flash PI=pi@standin`: the cross-built binary, configs and a
#      policy copied and installed through ssh/scp stand-ins that run the
#      commands locally (fake_ssh.sh, fake_scp.sh) into another root folder;
#   3. the installed unit passes `systemd-analyze verify`, and
#      `systemd-analyze security --offline=true` rates it <= 2.0;
#   4. the service user: made by systemd-sysusers in the staged root only
#      (fake_sysusers.sh refuses anything else), in group i2c, owning the
#      state folder, able to read every config; the daemon run as that
#      user without its capabilities warns and runs, and its checkpoint
#      lands in the state folder;
#   5. configs a person calibrated are kept on a second install, the user
#      stays the same, the unit follows the configured bus.
set -euo pipefail
cd "$(dirname "$0")/../.."
here=tests/firmware
work=$(pwd)/build/firmware/deploy-test
rm -rf "$work"
mkdir -p "$work"
pass=0
fail=0
host_user_before=$(getent passwd needsbot || true)
host_group_before=$(getent group i2c || true)
sysusers="bash $(pwd)/$here/fake_sysusers.sh $work/sysusers.log"
check() {  # check "what" command...
  local what=$1; shift
  if "$@"; then pass=$((pass + 1)); echo "ok: $what"
  else fail=$((fail + 1)); echo "FAILED: $what" >&2; fi
}

policy=build/firmware/host/tmp/policy_leg.nlp
task=build/firmware/host/tmp/task_leg.ini
[ -f "$policy" ] && [ -f "$task" ] || { echo "run test-firmware-unit first (it writes $policy)" >&2; exit 1; }
mkdir -p "$work/policy"
cp "$policy" "$work/policy/policy.nlp"
cp "$task" "$work/policy/policy.ini"

# 1. make install into a root folder
root1="$work/root-install"
log1="$work/systemctl-install.log"
make -s install DESTDIR="$root1" POLICY="$work/policy/policy.nlp" \
  SYSTEMCTL="bash $(pwd)/$here/fake_systemctl.sh $log1" SYSUSERS="$sysusers" > "$work/install.out"
check "install: binary" test -x "$root1/usr/local/bin/needsbotd"
check "install: configs" test -f "$root1/etc/needsbot/needsbot.ini" -a -f "$root1/etc/needsbot/servo_calibration.ini" -a -f "$root1/etc/needsbot/imu.ini" -a -f "$root1/etc/needsbot/robot.ini"
check "install: policy and task settings" cmp -s "$root1/var/lib/needsbot/policy.nlp" "$policy"
check "install: task settings" cmp -s "$root1/var/lib/needsbot/policy.ini" "$task"
check "install: unit" grep -q "^ExecStart=/usr/local/bin/needsbotd --config /etc/needsbot/needsbot.ini" "$root1/etc/systemd/system/needsbot.service"
check "install: daemon-reload, enable, restart" diff <(printf 'daemon-reload\nenable needsbot.service\nrestart needsbot.service\n') "$log1"
# the installed binary runs with the installed files (paths moved into the root)
sed -e "s|/etc/needsbot|$root1/etc/needsbot|g" -e "s|/var/lib/needsbot|$root1/var/lib/needsbot|g" \
  "$root1/etc/needsbot/needsbot.ini" > "$work/staged.ini"
check "install: staged files pass --check-config" bash -c \
  "'$root1/usr/local/bin/needsbotd' --config '$work/staged.ini' --bus emu --check-config > '$work/check.out' 2>&1"

# 4. the service user, its groups and paths (staged root only)
unit1="$root1/etc/systemd/system/needsbot.service"
# (failures are counted, never fatal: a missing user makes the rest fail)
ids=$(awk -F: '$1 == "needsbot" {print $3 ":" $4}' "$root1/etc/passwd" 2>/dev/null || true)
uid=${ids%%:*}; gid=${ids##*:}
[ -n "$uid" ] || { uid=65534; gid=65534; ids=none; }
echo "  service user: $(grep '^needsbot:' "$root1/etc/passwd" 2>/dev/null || echo none)"
echo "  its groups: $(awk -F: '$1 == "needsbot" || $4 ~ /(^|,)needsbot(,|$)/ {printf "%s%s(%s)", s, $1, $3; s=" "}' "$root1/etc/group" 2>/dev/null || true)"
for p in /etc/needsbot /etc/needsbot/needsbot.ini /etc/needsbot/robot.ini /etc/needsbot/imu.ini \
         /etc/needsbot/servo_calibration.ini /var/lib/needsbot /var/lib/needsbot/policy.nlp \
         /var/lib/needsbot/policy.ini /etc/sysusers.d/needsbot.conf; do
  echo "  $(stat -c '%A %u:%g' "$root1$p" 2>/dev/null || echo missing) $p"
done
echo "  unit: $(grep -E '^(User|Group|SupplementaryGroups|StateDirectory|WorkingDirectory|DeviceAllow|AmbientCapabilities)=' "$unit1" | paste -sd' ')"
check "user: needsbot made by systemd-sysusers --root in the staged root" grep -q -- "^--root=$root1 $root1/etc/sysusers.d/needsbot.conf$" "$work/sysusers.log"
check "user: a system uid, no login shell" awk -F: '$1 == "needsbot" && $3 > 0 && $3 < 1000 && $7 ~ /nologin$/ {f = 1} END {exit !f}' "$root1/etc/passwd"
check "user: member of group i2c (created in the staged root)" grep -Eq '^i2c:[^:]*:[0-9]+:(.*,)?needsbot(,|$)' "$root1/etc/group"
check "no user or group made on this machine" test "$(getent passwd needsbot || true)" = "$host_user_before" -a "$(getent group i2c || true)" = "$host_group_before"
# As root the checks switch to the service's uid (setpriv); a user's run
# (no chown, no uid switch) checks the same files as that user instead.
if [ "$(id -u)" = 0 ]; then
  as_user=(setpriv --reuid="$uid" --regid="$gid" --clear-groups)
  run_uid=$uid; who=needsbot
  check "state folder owned by needsbot, mode 0750" test "$(stat -c '%u:%g %a' "$root1/var/lib/needsbot")" = "$uid:$gid 750"
  check "policy and task settings owned by needsbot" test "$(stat -c '%u' "$root1/var/lib/needsbot/policy.nlp" "$root1/var/lib/needsbot/policy.ini" | sort -u)" = "$uid"
  check "configs stay root's" test "$(stat -c %u "$root1"/etc/needsbot/*.ini | sort -u)" = 0
else
  as_user=()
  run_uid=$(id -u); who=$(id -un)
  echo "skip: ownership by needsbot (not root: install.sh leaves it to systemd; checks run as $who)"
fi
readable_by_user() {  # readable_by_user FILE...: each readable as the service
  local f
  for f in "$@"; do
    "${as_user[@]}" test -r "$f" || { echo "not readable by $who: $f" >&2; return 1; }
  done
}
check "configs, policy and task settings readable by $who" readable_by_user \
  "$root1"/etc/needsbot/*.ini "$root1/var/lib/needsbot/policy.nlp" "$root1/var/lib/needsbot/policy.ini"
check "unit: User=needsbot, SupplementaryGroups=i2c" grep -qx "User=needsbot" "$unit1"
check "unit: group i2c" grep -qx "SupplementaryGroups=i2c" "$unit1"
check "unit: the configured bus only (DeviceAllow=/dev/i2c-1 rw, DevicePolicy=closed)" bash -c "grep -qx 'DeviceAllow=/dev/i2c-1 rw' '$unit1' && grep -qx 'DevicePolicy=closed' '$unit1'"
check "unit: CAP_SYS_NICE and CAP_IPC_LOCK only" bash -c "grep -qx 'AmbientCapabilities=CAP_SYS_NICE CAP_IPC_LOCK' '$unit1' && grep -qx 'CapabilityBoundingSet=CAP_SYS_NICE CAP_IPC_LOCK' '$unit1'"
ck=$(sed -n 's/^checkpoint[[:space:]]*=[[:space:]]*//p' "$root1/etc/needsbot/needsbot.ini")
echo "  [paths] checkpoint = $ck; unit $(grep -E '^(WorkingDirectory|StateDirectory)=' "$unit1" | paste -sd' ')"
check "checkpoints go to the state folder (= WorkingDirectory, StateDirectory)" bash -c "
  test '$(dirname "$ck")' = /var/lib/needsbot && grep -qx 'WorkingDirectory=/var/lib/needsbot' '$unit1' && grep -qx 'StateDirectory=needsbot' '$unit1'"
# The installed daemon as the service user, without CAP_SYS_NICE and
# CAP_IPC_LOCK and with no memlock or rtprio allowance: both refused, a
# warning each, and it runs (exit 0) and checkpoints into the state folder.
rm -f "$root1/var/lib/needsbot/checkpoint.nlp"
rc=0
( ulimit -l 0; ulimit -r 0
  [ "$(id -u)" != 0 ] || as_user+=(--inh-caps=-all --bounding-set=-all)
  exec "${as_user[@]}" \
    "$root1/usr/local/bin/needsbotd" --config "$work/staged.ini" --bus emu --clock real \
    --max-ticks 10 --learn ) 2> "$work/as-user.log" || rc=$?
grep -E "refused|checkpoint saved" "$work/as-user.log" | sed "s/^/  as $who: /" || true
check "as $who without privileges: exit 0" test "$rc" -eq 0
check "as $who: warns that memory locking was refused" grep -q "warning: memory locking (mlockall) refused" "$work/as-user.log"
check "as $who: warns that real-time priority was refused" grep -q "warning: real-time priority (SCHED_FIFO 50) refused" "$work/as-user.log"
check "as $who: checkpoint in the state folder, owned by $who" test "$(stat -c %u "$root1/var/lib/needsbot/checkpoint.nlp" 2>/dev/null)" = "$run_uid"

# 5. a calibrated file survives a reinstall; the user stays as it was; the
# bus named in the kept config is the device the new unit allows
echo "; calibrated by hand" >> "$root1/etc/needsbot/servo_calibration.ini"
sed -i 's|^i2c = /dev/i2c-1$|i2c = /dev/i2c-3|' "$root1/etc/needsbot/needsbot.ini"
make -s install DESTDIR="$root1" SYSTEMCTL= SYSUSERS="$sysusers" > "$work/install2.out"
check "reinstall keeps calibration" grep -q "calibrated by hand" "$root1/etc/needsbot/servo_calibration.ini"
check "reinstall leaves the new default beside it" test -f "$root1/etc/needsbot/servo_calibration.ini.dist"
check "reinstall: the same single needsbot user" test "$(grep -c '^needsbot:' "$root1/etc/passwd" 2>/dev/null):$(awk -F: '$1 == "needsbot" {print $3 ":" $4}' "$root1/etc/passwd" 2>/dev/null)" = "1:$ids"
check "reinstall: the unit allows the configured bus (/dev/i2c-3)" grep -qx "DeviceAllow=/dev/i2c-3 rw" "$unit1"
sed -i 's|^i2c = /dev/i2c-3$|i2c = /dev/i2c-1|' "$root1/etc/needsbot/needsbot.ini"

# 2. make flash through the ssh/scp stand-ins
root2="$work/root-flash"
log2="$work/systemctl-flash.log"
mkdir -p "$root2"
make -s flash PI=pi@standin POLICY="$work/policy/policy.nlp" \
  SSH="bash $(pwd)/$here/fake_ssh.sh $work/ssh.log" \
  SCP="bash $(pwd)/$here/fake_scp.sh" \
  REMOTE_TMP="$root2/tmp/needsbot-flash" SUDO= \
  REMOTE_ENV="DESTDIR=$root2 SYSTEMCTL='bash $(pwd)/$here/fake_systemctl.sh $log2' SYSUSERS='$sysusers'" > "$work/flash.out"
check "flash: went through ssh to pi@standin" grep -q "^pi@standin " "$work/ssh.log"
check "flash: aarch64 binary installed" bash -c "od -An -tx1 -j18 -N2 '$root2/usr/local/bin/needsbotd' | grep -q 'b7 00'"
check "flash: policy" cmp -s "$root2/var/lib/needsbot/policy.nlp" "$policy"
check "flash: unit" test -f "$root2/etc/systemd/system/needsbot.service"
check "flash: service restarted" grep -q "^restart needsbot.service" "$log2"
check "flash: service user needsbot made on the (stand-in) Pi" grep -qs "^needsbot:" "$root2/etc/passwd"

# 3. the installed unit passes systemd-analyze verify.  verify checks that
# ExecStart's binary exists on this machine, so the copy it reads points
# into the staged root; everything else is the installed file as is.
mkdir -p "$work/verify"
sed "s|/usr/local/bin/needsbotd|$root1/usr/local/bin/needsbotd|" \
  "$root1/etc/systemd/system/needsbot.service" > "$work/verify/needsbot.service"
check "systemd-analyze verify" bash -c "systemd-analyze verify '$work/verify/needsbot.service' > '$work/verify.out' 2>&1 && ! grep -q . '$work/verify.out' || { cat '$work/verify.out' >&2; false; }"
# ... and a broken unit does not pass (so the check can fail)
sed 's/^Restart=on-failure/Restart=sometimes/' "$work/verify/needsbot.service" > "$work/verify/needsbot-broken.service"
check "systemd-analyze flags a broken unit" bash -c "systemd-analyze verify '$work/verify/needsbot-broken.service' 2>&1 | grep -qi 'restart specifier'"
# ... and its sandbox rates <= 2.0 (0 safe .. 10 unsafe); the same unit
# without the sandbox (everything from "# Who:" on) rates above, so the
# check can fail.
exposure() {  # exposure UNIT_FILE
  systemd-analyze security --offline=true "$1" 2>&1 |
    sed -n 's/.*Overall exposure level for [^ ]*: \([0-9.]*\).*/\1/p'
}
sed '/^# Who:/,/^\[Install\]/{/^\[Install\]/!d}' "$work/verify/needsbot.service" > "$work/verify/needsbot-bare.service"
score=$(exposure "$work/verify/needsbot.service")
bare=$(exposure "$work/verify/needsbot-bare.service")
echo "  systemd-analyze security --offline=true: exposure $score (limit 2.0; the unit without its sandbox: $bare)"
check "systemd-analyze security: exposure <= 2.0" awk -v s="$score" 'BEGIN {exit !(s != "" && s + 0 <= 2.0)}'
check "systemd-analyze security: the unsandboxed unit rates > 2.0" awk -v s="$bare" 'BEGIN {exit !(s != "" && s + 0 > 2.0)}'

echo "firmware deploy: $pass passed, $fail failed"
[ "$fail" -eq 0 ]
