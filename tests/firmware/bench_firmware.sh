#!/usr/bin/env bash
# make bench-firmware: the runtime on the built-in emulated robot.
#   1. 10,000 ticks on the virtual clock: resident memory at start and
#      after 10,000 ticks, tick CPU time;
#   2. 1,000 ticks (20 s) on the real clock: period p99 jitter and tick CPU
#      time against the 20 ms period.
# Targets: tick CPU <= 5% of the period, p99 jitter <= 1 ms, RSS constant.
set -euo pipefail
cd "$(dirname "$0")/../.."
bin=${1:-build/firmware/host/needsbotd}
out=build/firmware/bench
mkdir -p "$out"
FW_TEST_TMP=build/firmware/host/tmp build/firmware/host/test_firmware > "$out/fixtures.log" 2>&1 || {
  echo "bench: the unit tests (which write the bench fixtures) failed; see $out/fixtures.log" >&2; exit 1; }
cfg=build/firmware/host/tmp/greedy.ini

"$bin" --config "$cfg" --bus emu --clock virtual --max-ticks 10000 2> "$out/virtual.log"
rss0=$(sed -n 's/.*start: .*RSS \([0-9]*\) KiB.*/\1/p' "$out/virtual.log")
rss1=$(sed -n 's/.*stop: .*RSS \([0-9]*\) KiB.*/\1/p' "$out/virtual.log")
cpu_v=$(sed -n 's/.*timing (whole run):.*cpu mean=\([0-9.]*\) us.*/\1/p' "$out/virtual.log")

# As the systemd unit runs it: SCHED_FIFO priority 50 (when allowed here).
rt=""
sched="default scheduling (chrt -f not allowed here)"
if chrt -f 50 true 2>/dev/null; then rt="chrt -f 50"; sched="SCHED_FIFO 50 as in the systemd unit"; fi
$rt "$bin" --config "$cfg" --bus emu --clock real --max-ticks 1000 2> "$out/real.log"
line=$(grep "timing (whole run)" "$out/real.log")
p99=$(sed -n 's/.*jitter p99=\([0-9.]*\) ms.*/\1/p' <<< "$line")
cpu=$(sed -n 's/.*cpu mean=\([0-9.]*\) us.*/\1/p' <<< "$line")
cpumax=$(sed -n 's/.*cpu mean=[0-9.]* us max=\([0-9.]*\) us.*/\1/p' <<< "$line")
pct=$(sed -n 's/.*(\([0-9.]*\)% of the period).*/\1/p' <<< "$line")
over=$(sed -n 's/.*overruns=\([0-9]*\).*/\1/p' <<< "$line")
mean=$(sed -n 's/.*period mean=\([0-9.]*\) ms.*/\1/p' <<< "$line")

echo "bench-firmware (emulated bus, $(nproc) cores shared, $(uname -m))"
echo "  real clock, 1000 ticks ($sched): period mean $mean ms, p99 jitter $p99 ms (target <= 1 ms), overruns $over"
echo "  tick CPU time: mean $cpu us, max $cpumax us = $pct% of the 20 ms period (target <= 5%)"
echo "  virtual clock, 10000 ticks: tick CPU mean $cpu_v us"
echo "  RSS at start $rss0 KiB, after 10000 ticks $rss1 KiB (target: unchanged)"
awk -v p="$p99" -v c="$pct" -v a="$rss0" -v b="$rss1" 'BEGIN {
  ok = (p <= 1.0) && (c <= 5.0) && (a == b);
  print ok ? "  targets met" : "  TARGET MISSED"; exit ok ? 0 : 1 }'
