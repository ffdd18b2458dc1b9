#!/usr/bin/env bash
# Gather what a robot needs into one folder: the binary, configs, robot
# description, unit template, install script and (optionally) a policy with
# its task settings (the .ini the trainer wrote beside it).
#
#   bundle.sh OUT_DIR BINARY [POLICY]
set -euo pipefail
out=${1:?usage: bundle.sh OUT_DIR BINARY [POLICY]}
bin=${2:?binary}
policy=${3:-}
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
rm -rf "$out"
mkdir -p "$out/config"
cp "$bin" "$out/needsbotd"
cp "$root"/firmware/config/needsbot.ini "$root"/shared/servo_calibration.ini \
   "$root"/shared/imu.ini "$out/config/"
cp "$root/shared/robot.ini" "$out/robot.ini"
cp "$here/needsbot.service.in" "$here/needsbot.sysusers" "$here/install.sh" "$out/"
if [ -n "$policy" ]; then
  [ -f "$policy" ] || { echo "bundle: policy $policy not found" >&2; exit 2; }
  task="${policy%.*}.ini"
  [ -f "$task" ] || { echo "bundle: $task (the policy's task settings) not found; fix: give the policy the trainer wrote, with its .ini beside it" >&2; exit 2; }
  cp "$policy" "$out/policy.nlp"
  cp "$task" "$out/policy.ini"
fi
echo "bundle: $out"
