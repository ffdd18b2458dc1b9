#!/usr/bin/env bash
# The wheel, as a user gets it: `pip wheel .` builds it, a fresh venv
# outside the checkout installs it (dependencies from PyPI, or pip's cache),
# and from an empty folder elsewhere it trains, evaluates and runs the
# bring-up tools, finding its data files (robot.ini, the example servo
# calibration and IMU settings) inside the installed package.
#
#   test_wheel.sh PYTHON     PYTHON: the project venv's python (builds the wheel)
set -euo pipefail
cd "$(dirname "$0")/../.."
root=$(pwd)
py=${1:?usage: test_wheel.sh PYTHON}
work=$(mktemp -d /tmp/needsbot-wheel.XXXXXX)
trap 'rm -rf "$work"' EXIT
log=$root/build/package
rm -rf "$log" && mkdir -p "$log"
pass=0
check() {  # check "what" command...
  local what=$1; shift
  if "$@" >> "$log/checks.log" 2>&1; then pass=$((pass + 1)); echo "ok: $what"
  else echo "FAILED: $what (log: $log/checks.log)" >&2; tail -n 30 "$log/checks.log" >&2; exit 1; fi
}

# 1. the wheel (built with the venv's setuptools and cffi: no download)
"$py" -m pip wheel --no-deps --no-build-isolation -w "$work/dist" . > "$log/wheel.log" 2>&1 || {
  tail -n 30 "$log/wheel.log" >&2; echo "FAILED: pip wheel ." >&2; exit 1; }
whl=$(ls "$work"/dist/needsbot-*.whl)
echo "ok: built $(basename "$whl")"
"$py" -c 'import sys, zipfile; print("\n".join(zipfile.ZipFile(sys.argv[1]).namelist()))' \
  "$whl" > "$log/wheel-files.txt"
# only the needsbot namespace, the data files and both extension modules
tops=$(cut -d/ -f1 "$log/wheel-files.txt" | sort -u | grep -v '\.dist-info$')
check "one top-level package (needsbot), got: $(echo $tops)" test "$tops" = needsbot
for f in needsbot/shared/robot.ini needsbot/shared/servo_calibration.ini needsbot/shared/imu.ini \
         needsbot/sim/quadruped/robots.ini; do
  check "wheel holds $f" grep -qx "$f" "$log/wheel-files.txt"
done
check "wheel holds both cffi modules" bash -c \
  "grep -q '^needsbot/core/_nl\..*so$' '$log/wheel-files.txt' && grep -q '^needsbot/sim/_native\..*so$' '$log/wheel-files.txt'"

# 2. a fresh venv outside the checkout
python3 -m venv "$work/venv" > "$log/venv.log" 2>&1
"$work/venv/bin/pip" install -q "$whl" > "$log/install.log" 2>&1 || {
  tail -n 30 "$log/install.log" >&2; echo "FAILED: pip install the wheel" >&2; exit 1; }
echo "ok: installed into a fresh venv ($work/venv)"
nb=$work/venv/bin/needsbot

# 3. from an empty folder elsewhere
mkdir -p "$work/elsewhere" && cd "$work/elsewhere"
export MPLBACKEND=Agg
check "needsbot --help lists the commands" bash -c "'$nb' --help | grep -q 'train quadruped'"
check "data files resolve inside site-packages" "$work/venv/bin/python" -c "
import needsbot, needsbot.core.robot as r
p = str(needsbot.data_file('robot.ini'))
assert '/site-packages/needsbot/shared/' in p and p.startswith('$work'), p
assert str(r.DEFAULT_ROBOT_INI) == p
assert not any(m.split('.')[0] in ('sim', 'trainer', 'tools') for m in __import__('sys').modules)"
check "train quadruped" "$nb" train quadruped --episodes 2 --max-actions 40 --seed 1 \
  --out quad --no-progress
check "evaluate" "$nb" evaluate quad/policy.nlp --episodes 1 --max-actions 40 --no-progress \
  --gif-frames 4
check "evaluate --robots (robots.ini found)" "$nb" evaluate quad/policy.nlp --episodes 1 \
  --max-actions 10 --robots nominal,bumpy --no-trot --no-progress --out quad/rob
check "train cartpole" "$nb" train cartpole --episodes 30 --seed 1 --out cart --no-progress
check "imu --emulate" "$nb" imu --emulate --count 2 --rate 50
check "i2cscan --emulate" "$nb" i2cscan --emulate
check "servo-cal --emulate" bash -c "echo 'c s q' | '$nb' servo-cal --emulate --slew 50"
check "policy inspect" "$nb" policy inspect quad/policy.nlp
check "plot" "$nb" plot quad/
check "outputs" test -f quad/policy.nlp -a -f quad/eval/evaluation.json -a -f cart/episodes.csv \
  -a -f imu.ini -a -f servo_calibration.ini -a -f quad/rob/robustness.md
echo "package: $pass checks passed; the wheel installs and runs from any directory"
