#!/usr/bin/env bash
# SIGTERM and SIGINT to the real binary (built-in emulated robot, real
# 50 Hz clock): safe stop, rest pose, PWM off, exit 0, the log says why.
# A bad config value, a key or a section given twice: exit 78 naming the
# key and the fix.
set -euo pipefail
cd "$(dirname "$0")/../.."
bin=${1:-build/firmware/host/needsbotd}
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
echo "ok: bad config refused (exit 78): $(sed 's/^needsbotd: error: //' "$out/bad.log")"
# A key or a section given twice in needsbot.ini (inih alone would merge
# them, the last value winning: the loop would run at 5 Hz): exit 78
# naming the file, the line, [section] key and the fix.
for what in key section; do
  f=$out/twice-$what.ini
  if [ "$what" = key ]; then
    sed '/^\[loop\]$/a rate_hz = 5' firmware/config/needsbot.ini > "$f"
    line=$(grep -n '^rate_hz = 50$' "$f" | cut -d: -f1)
    want="$f:$line: [loop] rate_hz given twice"
  else
    { cat firmware/config/needsbot.ini; printf '[loop]\nrate_hz = 5\n'; } > "$f"
    line=$(grep -n '^\[loop\]$' "$f" | tail -1 | cut -d: -f1)
    want="$f:$line: [loop] given twice"
  fi
  rc=0; "$bin" --config "$f" --bus emu --check-config 2> "$out/twice-$what.log" > /dev/null || rc=$?
  [ "$rc" -eq 78 ] && grep -qF "$want" "$out/twice-$what.log" &&
    grep -qF "fix: remove one of them" "$out/twice-$what.log" \
    || { echo "$what given twice: exit $rc, want 78 and \"$want\"" >&2; cat "$out/twice-$what.log" >&2; exit 1; }
  echo "ok: $what given twice refused (exit 78): $(sed 's/^needsbotd: error: //' "$out/twice-$what.log")"
done
