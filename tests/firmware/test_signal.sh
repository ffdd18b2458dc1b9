#!/usr/bin/env bash
# SIGTERM and SIGINT to the real binary (built-in emulated robot, real
# 50 Hz clock): safe stop, rest pose, PWM off, exit 0, the log says why.
# A bad config value: exit 78 naming the key and the fix.
set -euo pipefail
cd "$(dirname "$0")/../.."
bin=${1:-build/firmware/host/needsbot}
cfg=build/firmware/host/tmp/greedy.ini      # written by test-firmware-unit
out=build/firmware/host/signal-test
mkdir -p "$out"
# TERM while walking (after the 0.7 s start-up), INT during the start-up
for sig in TERM INT; do
  "$bin" --config "$cfg" --bus emu --clock real --max-ticks 0 2> "$out/$sig.log" &
  pid=$!
  if [ "$sig" = TERM ]; then sleep 1.5; else sleep 0.5; fi
  kill -"$sig" "$pid"
  rc=0; wait "$pid" || rc=$?
  [ "$rc" -eq 0 ] || { echo "SIG$sig: exit $rc" >&2; cat "$out/$sig.log" >&2; exit 1; }
  grep -q "safe stop: signal" "$out/$sig.log"
  grep -q "servos at rest pose, PWM off" "$out/$sig.log"
  grep -q "timing (whole run): ticks=" "$out/$sig.log"
  echo "ok: SIG$sig -> safe stop, PWM off, exit 0"
done
printf '[loop]\nrate_hz = fast\n' > "$out/bad.ini"
rc=0; "$bin" --config "$out/bad.ini" 2> "$out/bad.log" || rc=$?
[ "$rc" -eq 78 ] && grep -q "rate_hz = fast: not a number; fix:" "$out/bad.log" \
  || { echo "bad config: exit $rc" >&2; cat "$out/bad.log" >&2; exit 1; }
echo "ok: bad config refused (exit 78): $(sed 's/^needsbot: error: //' "$out/bad.log")"
