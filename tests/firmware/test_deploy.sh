#!/usr/bin/env bash
# Deployment, for real, against stand-ins on this machine:
#   1. `make install DESTDIR=<root>`: the native install steps into a root
#      folder, systemctl replaced by a recorder;
#   2. `make flash PI=pi@standin`: the cross-built binary, configs and a
#      policy copied and installed through ssh/scp stand-ins that run the
#      commands locally (fake_ssh.sh, fake_scp.sh) into another root folder;
#   3. the installed unit passes `systemd-analyze verify`;
#   4. configs a person calibrated are kept on a second install.
set -euo pipefail
cd "$(dirname "$0")/../.."
here=tests/firmware
work=$(pwd)/build/firmware/deploy-test
rm -rf "$work"
mkdir -p "$work"
pass=0
fail=0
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
  SYSTEMCTL="bash $(pwd)/$here/fake_systemctl.sh $log1" > "$work/install.out"
check "install: binary" test -x "$root1/usr/local/bin/needsbot"
check "install: configs" test -f "$root1/etc/needsbot/needsbot.ini" -a -f "$root1/etc/needsbot/servo_calibration.ini" -a -f "$root1/etc/needsbot/imu.ini" -a -f "$root1/etc/needsbot/robot.ini"
check "install: policy and task settings" cmp -s "$root1/var/lib/needsbot/policy.nlp" "$policy"
check "install: task settings" cmp -s "$root1/var/lib/needsbot/policy.ini" "$task"
check "install: unit" grep -q "^ExecStart=/usr/local/bin/needsbot --config /etc/needsbot/needsbot.ini" "$root1/etc/systemd/system/needsbot.service"
check "install: daemon-reload, enable, restart" diff <(printf 'daemon-reload\nenable needsbot.service\nrestart needsbot.service\n') "$log1"
# the installed binary runs with the installed files (paths moved into the root)
sed -e "s|/etc/needsbot|$root1/etc/needsbot|g" -e "s|/var/lib/needsbot|$root1/var/lib/needsbot|g" \
  "$root1/etc/needsbot/needsbot.ini" > "$work/staged.ini"
check "install: staged files pass --check-config" bash -c \
  "'$root1/usr/local/bin/needsbot' --config '$work/staged.ini' --bus emu --check-config > '$work/check.out' 2>&1"
# a calibrated file survives a reinstall
echo "; calibrated by hand" >> "$root1/etc/needsbot/servo_calibration.ini"
make -s install DESTDIR="$root1" SYSTEMCTL= > "$work/install2.out"
check "reinstall keeps calibration" grep -q "calibrated by hand" "$root1/etc/needsbot/servo_calibration.ini"
check "reinstall leaves the new default beside it" test -f "$root1/etc/needsbot/servo_calibration.ini.dist"

# 2. make flash through the ssh/scp stand-ins
root2="$work/root-flash"
log2="$work/systemctl-flash.log"
mkdir -p "$root2"
make -s flash PI=pi@standin POLICY="$work/policy/policy.nlp" \
  SSH="bash $(pwd)/$here/fake_ssh.sh $work/ssh.log" \
  SCP="bash $(pwd)/$here/fake_scp.sh" \
  REMOTE_TMP="$root2/tmp/needsbot-flash" SUDO= \
  REMOTE_ENV="DESTDIR=$root2 SYSTEMCTL='bash $(pwd)/$here/fake_systemctl.sh $log2'" > "$work/flash.out"
check "flash: went through ssh to pi@standin" grep -q "^pi@standin " "$work/ssh.log"
check "flash: aarch64 binary installed" bash -c "od -An -tx1 -j18 -N2 '$root2/usr/local/bin/needsbot' | grep -q 'b7 00'"
check "flash: policy" cmp -s "$root2/var/lib/needsbot/policy.nlp" "$policy"
check "flash: unit" test -f "$root2/etc/systemd/system/needsbot.service"
check "flash: service restarted" grep -q "^restart needsbot.service" "$log2"

# 3. the installed unit passes systemd-analyze verify.  verify checks that
# ExecStart's binary exists on this machine, so the copy it reads points
# into the staged root; everything else is the installed file as is.
mkdir -p "$work/verify"
sed "s|/usr/local/bin/needsbot|$root1/usr/local/bin/needsbot|" \
  "$root1/etc/systemd/system/needsbot.service" > "$work/verify/needsbot.service"
check "systemd-analyze verify" bash -c "systemd-analyze verify '$work/verify/needsbot.service' > '$work/verify.out' 2>&1 && ! grep -q . '$work/verify.out' || { cat '$work/verify.out' >&2; false; }"
# ... and a broken unit does not pass (so the check can fail)
sed 's/^Restart=on-failure/Restart=sometimes/' "$work/verify/needsbot.service" > "$work/verify/needsbot-broken.service"
check "systemd-analyze flags a broken unit" bash -c "systemd-analyze verify '$work/verify/needsbot-broken.service' 2>&1 | grep -qi 'restart specifier'"

echo "firmware deploy: $pass passed, $fail failed"
[ "$fail" -eq 0 ]
