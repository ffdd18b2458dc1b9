#!/usr/bin/env bash
# The cross-built needsbot runs under qemu-user on the built-in emulated
# robot and makes the same decisions as the host build.
#   test_cross_binary.sh "QEMU_RUN" BINARY
set -euo pipefail
cd "$(dirname "$0")/../.."
run=$1
bin=$2
arch=$(basename "$(dirname "$bin")")
cfg=build/firmware/host/tmp/greedy.ini     # written by test-firmware-unit
host=build/firmware/host/needsbotd
out=build/firmware/$arch/cross-run
mkdir -p "$out"
[ -f "$cfg" ] || { echo "run test-firmware-unit first (it writes $cfg)" >&2; exit 1; }
$host --config "$cfg" --bus emu --clock virtual --max-ticks 400 \
  --log-csv "$out/host.csv" 2> "$out/host.log"
env $run "$bin" --config "$cfg" --bus emu --clock virtual --max-ticks 400 \
  --log-csv "$out/cross.csv" 2> "$out/cross.log"
grep -q "stop: tick limit reached after" "$out/cross.log"
# decisions: tick, phase, state key, primitive, decided
cut -d, -f1,3,12,13,14 "$out/host.csv" > "$out/host.dec"
cut -d, -f1,3,12,13,14 "$out/cross.csv" > "$out/cross.dec"
n=$(grep -c ',1$' "$out/host.dec" || true)
[ "$n" -gt 50 ] || { echo "too few decisions ($n) to compare" >&2; exit 1; }
diff -q "$out/host.dec" "$out/cross.dec"
echo "$arch: needsbot under qemu-user: 400 ticks, $n decisions identical to the x86-64 build"
