"""tools/servo_cal.py driven by scripted keys on the emulated PCA9685; the
file it reads and writes goes through the firmware's key table
(needsbot.core.servo over shared/nl_servo.c)."""
import configparser
import io
import math
import os
import re
from dataclasses import replace

import pytest

from needsbot.core.servo import (PULSE_MAX_US, PULSE_MIN_US, ServoCalibration, ServoConfigError,
                                 ServoJoint)
from needsbot.tools import servo_cal as sc
from needsbot.chips import PCA9685
from needsbot.tools.emulated import EmulatedSMBus
from needsbot.core.robot import load_robot
from needsbot.tools.servo_cal import JOINT_NAMES, joints_of, nominal, save_servo_cal


def no_sleep(_seconds):
    """Tests never wait for real time."""

ROBOT = sc.DEFAULT_ROBOT_INI


def run(tmp_path, keys, extra=(), bus=None, sleep=no_sleep):
    """Run the tool on an emulated board; returns (rc, model, output)."""
    if bus is None:
        bus = EmulatedSMBus(bus=1)
        bus.add(0x40, PCA9685(record=True))
    out = io.StringIO()
    path = tmp_path / "servo_cal.ini"
    rc = sc.main(["--file", str(path), "--robot", ROBOT, *extra], keys=keys, out=out, bus=bus,
                 sleep=sleep)
    return rc, bus.devices[0x40], out.getvalue()


def load_joints(robot_ini):
    return joints_of(load_robot(robot_ini))


def load(path):
    """The file's joints by name, read by the firmware's rules."""
    return dict(zip(JOINT_NAMES, ServoCalibration(path).joints))


def tick(model):
    """One count of the chip's grid, in us."""
    return model.grid.frame_us / 4096


def test_joints_and_channels_come_from_robot_ini():
    joints = load_joints(ROBOT)
    assert [j.name for j in joints] == JOINT_NAMES
    assert len({j.channel for j in joints}) == 12
    for j in joints:
        assert j.lower_rad <= j.rest_rad <= j.upper_rad
        d = nominal(j)
        assert PULSE_MIN_US <= d.min_us <= d.us(j.rest_rad) <= d.max_us <= PULSE_MAX_US
        assert d.calibrated == 0 and d.channel == j.channel


def test_fresh_calibration_session_writes_the_file(tmp_path):
    # fl_abd: 3 steps of 10 us up, set centre; flip direction; next joint
    # (fl_hip): bigger step (50), down twice, set min; save, quit.
    keys = ["+", "+", "+", "c", "d", "n", "]", "-", "-", "<", "s", "q"]
    rc, model, out = run(tmp_path, keys)
    assert rc == 0, out
    cals = load(tmp_path / "servo_cal.ini")
    j = {x.name: x for x in load_joints(ROBOT)}
    assert cals["fl_abd"] == replace(nominal(j["fl_abd"]), center_us=1530, direction=-1,
                                     calibrated=1)
    # a limit alone does not calibrate a joint: its centre was never set
    assert cals["fl_hip"] == replace(nominal(j["fl_hip"]), min_us=1400)
    assert cals["fl_knee"] == nominal(j["fl_knee"])
    assert ServoCalibration(tmp_path / "servo_cal.ini").uncalibrated == JOINT_NAMES[1:]
    assert "(read back OK); not calibrated yet (calibrated = 0" in out and " ".join(JOINT_NAMES[1:]) in out
    assert "does not exist yet: every joint starts at nominal values" in out
    assert "NOT CALIBRATED" in out.splitlines()[2]       # fl_abd before c
    assert not os.path.exists(str(tmp_path / "servo_cal.ini.tmp"))
    # Quit turns every output off.
    assert all(model.pulse_us(ch) is None for ch in range(16))


def test_a_calibration_in_progress_resumes(tmp_path):
    """Session 1 calibrates fl_abd; session 2 reads the file (the other
    joints at nominal values, calibrated = 0), calibrates fr_knee; every
    joint done so far stays calibrated."""
    rc, _, _ = run(tmp_path, ["+", "c", "s", "q"])
    rc, model, out = run(tmp_path, ["-", "c", "s", "q"], extra=["--joint", "fr_knee"])
    assert rc == 0
    assert re.search(r"read \S+servo_cal.ini: 1 of 12 joints calibrated, not yet \(nominal "
                     r"values, calibrated = 0\): fl_hip fl_knee fr_abd", out), out
    cals = load(tmp_path / "servo_cal.ini")
    assert cals["fl_abd"].calibrated == 1 and cals["fl_abd"].center_us == 1510
    assert cals["fr_knee"].calibrated == 1 and cals["fr_knee"].center_us == 1490
    assert [n for n, s in cals.items() if s.calibrated] == ["fl_abd", "fr_knee"]
    text = (tmp_path / "servo_cal.ini").read_text()
    assert "; not calibrated yet: fl_hip fl_knee fr_abd fr_hip rl_abd" in text
    assert "firmware refuses to drive\n; it on a real I2C bus" in text


def test_every_joint_calibrated(tmp_path):
    keys = [k for _ in JOINT_NAMES for k in ("c", "n")] + ["s", "q"]
    rc, _, out = run(tmp_path, keys)
    assert rc == 0 and "every joint calibrated" in out
    assert ServoCalibration(tmp_path / "servo_cal.ini").uncalibrated == []
    assert "not calibrated yet" not in (tmp_path / "servo_cal.ini").read_text()


def test_moving_servo_pulses_are_what_the_keys_say(tmp_path):
    rc, model, _ = run(tmp_path, ["+", "+", "-", "]", "]", "+", "q"])
    ch0 = [p for p in model.channel_history(0) if p is not None]
    expect = [1500, 1510, 1520, 1510, 1530, 1550, 1560]  # 50 us ramped in 20 us steps
    assert len(ch0) == len(expect)
    for got, want in zip(ch0, expect):
        assert abs(got - want) <= tick(model) / 2 + 1e-9


def test_ramps_wait_one_pwm_frame_per_step(tmp_path):
    # 50 us at 20 us per step: three steps, each held for one frame of the
    # chip's grid (robot.ini's control_hz, the firmware's frame).
    waits = []
    rc, model, _ = run(tmp_path, ["]", "]", "+", "q"], sleep=waits.append)
    frames = [w for w in waits if w > 0.001]           # not the oscillator's 500 us
    assert frames == [1.0 / model.grid.frame_hz] * 3


def write_cal(tmp_path, **changes):
    joints = load_joints(ROBOT)
    servos = [nominal(j) for j in joints]
    servos[0] = replace(servos[0], **changes)
    save_servo_cal(str(tmp_path / "servo_cal.ini"), servos)
    return servos


def test_existing_file_never_jumps_or_exceeds_limits(tmp_path):
    # fl_abd saved off-centre with narrow limits.
    write_cal(tmp_path, center_us=1700, min_us=1650, max_us=1760)
    keys = ["]", "]"] + ["+"] * 6 + ["-"] * 12 + ["r", "z", "q"]
    rc, model, out = run(tmp_path, keys, extra=["--slew", "20"])
    assert rc == 0
    ch0 = model.channel_history(0)
    pulses = [p for p in ch0 if p is not None]
    t = tick(model)
    # The first pulse this channel ever gets is the saved centre.
    assert abs(pulses[0] - 1700) <= t
    # Never outside the saved limits, never more than the slew per write.
    assert min(pulses) >= 1650 - t and max(pulses) <= 1760 + t
    assert max(abs(b - a) for a, b in zip(pulses, pulses[1:])) <= 20 + t
    # 50 us steps did reach both limits (the clamp was the limit, not a stall).
    assert abs(max(pulses) - 1760) <= t and abs(min(pulses) - 1650) <= t
    # Other channels stayed off the whole session.
    assert all(p is None for ch, p in model.history if ch != 0)


def test_a_file_the_firmware_refuses_is_refused(tmp_path, capsys):
    # A centre outside the limits: the firmware's message, nothing moves.
    write_cal(tmp_path)
    path = tmp_path / "servo_cal.ini"
    path.write_text(path.read_text().replace("center_us = 1500", "center_us = 2450", 1))
    rc, model, _ = run(tmp_path, ["q"])
    err = capsys.readouterr().err
    assert rc == 1 and model.history == []  # nothing moved
    assert err.startswith(f"error: {path}: [servo.fl_abd] center_us: center_us outside "
                          "min_us..max_us; fix"), err
    assert "move it away to start from nominal values" in err and "Traceback" not in err
    # ... and a centre inside: a joint switch starts each at its centre.
    servos = write_cal(tmp_path, center_us=1300, min_us=1200, max_us=1400)
    rc, model, _ = run(tmp_path, ["n", "p", "q"])
    first = {}
    for ch, p in model.history:
        if p is not None:
            first.setdefault(ch, p)
    t = tick(model)
    assert abs(first[0] - 1300) <= t and abs(first[servos[1].channel] - servos[1].center_us) <= t


@pytest.mark.parametrize("edit, needle", [
    # a partial file (the tool itself always writes all twelve)
    (lambda t: t[:t.index("[servo.fr_abd]")], r"\[servo.fr_abd\]: section missing; fix"),
    # a file from before the calibrated key
    (lambda t: t.replace("calibrated = 0\n", ""), r"\[servo.fl_abd\] calibrated: key missing; fix"),
    (lambda t: t.replace("direction = 1", "direction = 2", 1),
     r"\[servo.fl_abd\] direction = 2: bad value; fix.*1 or -1"),
    (lambda t: t.replace("[servo.fl_hip]", "[servo.fl_hip]\nspeed = 3", 1),
     r"\[servo.fl_hip\] speed = 3: unknown key; fix"),
    (lambda t: t.replace("[servo.fl_hip]", "[servo.tail]", 1), r"\[servo.tail\] .*unknown joint"),
    (lambda t: t.replace("min_us = ", "min_us = 300 ; was ", 1),
     r"\[servo.fl_abd\] min_us = 300: bad value"),
    (lambda t: "[servo.fl_hip\n", "a section header without"),
])
def test_bad_calibration_files_name_the_problem(tmp_path, capsys, edit, needle):
    write_cal(tmp_path)
    path = tmp_path / "servo_cal.ini"
    path.write_text(edit(path.read_text()))
    rc, model, _ = run(tmp_path, ["q"])
    err = capsys.readouterr().err
    assert rc == 1 and model.history == [] and "Traceback" not in err
    assert re.match(rf"error: {re.escape(str(path))}(:\d+)?: ", err) and re.search(needle, err), err


def test_numbers_as_the_firmware_reads_them(tmp_path):
    """Fractions of a us and exponents load (the tool once took integers
    only), and the session starts at that centre."""
    write_cal(tmp_path)
    path = tmp_path / "servo_cal.ini"
    path.write_text(path.read_text().replace("center_us = 1500", "center_us = 1.5025e3", 1))
    rc, model, out = run(tmp_path, ["+", "c", "s", "q"])
    assert rc == 0
    assert abs(model.channel_history(0)[0] - 1502.5) <= tick(model) / 2
    assert "centre = 1512.5 us (calibrated)" in out
    assert load(path)["fl_abd"].center_us == 1512.5


def test_free_limits_explore_then_ramp_back(tmp_path):
    write_cal(tmp_path, center_us=1500, min_us=1400, max_us=1600)
    keys = ["]", "]"] + ["+"] * 3 + ["f"] + ["+"] * 4 + [">", "f", "-", "s", "q"]
    rc, model, out = run(tmp_path, keys)
    assert "LIMITS FREE: moves now go 400..2600 us" in out
    assert load(tmp_path / "servo_cal.ini")["fl_abd"].max_us == 1800  # 1600 + 4 x 50 free, set as max
    pulses = [p for p in model.channel_history(0) if p is not None]
    assert max(abs(b - a) for a, b in zip(pulses, pulses[1:])) <= 20 + tick(model)


def test_free_mode_stops_at_the_pulses_a_calibration_may_name(tmp_path):
    # 30 x 50 us down from 1500 would be 0 us: free mode stops at 400 us,
    # the C table's smallest pulse, and that limit saves.
    keys = ["f", "]", "]"] + ["-"] * 30 + ["<", "s", "q"]
    rc, model, out = run(tmp_path, keys)
    pulses = [p for p in model.channel_history(0) if p is not None]
    assert min(pulses) == pytest.approx(PULSE_MIN_US, abs=tick(model) / 2)
    assert load(tmp_path / "servo_cal.ini")["fl_abd"].min_us == PULSE_MIN_US


def test_free_mode_off_ramps_back_inside_limits(tmp_path):
    write_cal(tmp_path, center_us=1500, min_us=1400, max_us=1600)
    keys = ["]", "]", "f"] + ["+"] * 5 + ["f", "q"]
    rc, model, out = run(tmp_path, keys)
    pulses = [p for p in model.channel_history(0) if p is not None]
    t = tick(model)
    assert max(pulses) == pytest.approx(1750, abs=t)
    assert pulses[-1] == pytest.approx(1600, abs=t)  # back to max_us, ramped
    assert max(abs(b - a) for a, b in zip(pulses, pulses[1:])) <= 20 + t


def test_ninety_degree_key_sets_scale_and_direction(tmp_path):
    # From centre 1500 down 1000 us (20 x 50): that point is +90 degrees.
    keys = ["f", "]", "]"] + ["-"] * 20 + ["<", "9", "s", "q"]
    rc, _, out = run(tmp_path, keys)
    cal = load(tmp_path / "servo_cal.ini")["fl_abd"]
    assert cal.direction == -1 and cal.min_us == 500
    assert cal.us_per_rad == pytest.approx(1000 / (math.pi / 2), abs=0.05)


def test_refuses_limits_on_the_wrong_side_of_centre(tmp_path):
    rc, _, out = run(tmp_path, ["+", "<", "-", "-", ">", "q"])
    assert "min 1510 us would be above the centre" in out
    assert "max 1490 us would be below the centre" in out
    assert not (tmp_path / "servo_cal.ini").exists()


def test_save_refuses_what_the_firmware_refuses(tmp_path):
    # min_us = max_us (both set at the centre): the centre may sit on a
    # limit, but the key table wants min_us < max_us.
    rc, _, out = run(tmp_path, ["c", "<", ">", "s", "q", "q"])
    path = tmp_path / "servo_cal.ini"
    assert f"NOT SAVED: {path}: [servo.fl_abd] min_us: min_us >= max_us; fix" in out
    assert not path.exists()


def test_save_checks_through_the_key_table(tmp_path):
    servos = [nominal(j) for j in load_joints(ROBOT)]
    bad = list(servos)
    bad[1] = replace(bad[1], channel=servos[0].channel)
    with pytest.raises(ServoConfigError, match=r"\[servo.fl_hip\] channel: channel used twice"):
        save_servo_cal(str(tmp_path / "x.ini"), bad)
    bad = list(servos)
    bad[0] = replace(bad[0], min_us=1500.0, max_us=1500.0)
    with pytest.raises(ServoConfigError, match=r"\[servo.fl_abd\] min_us: min_us >= max_us"):
        save_servo_cal(str(tmp_path / "x.ini"), bad)
    assert not (tmp_path / "x.ini").exists()


def test_unsaved_changes_need_a_second_quit(tmp_path):
    rc, model, out = run(tmp_path, ["+", "c", "q", "+", "q", "q"])
    assert "q again to quit without saving" in out
    assert not (tmp_path / "servo_cal.ini").exists()
    assert "changes NOT saved" in out
    # The second 'q' ended it: the '+' between did move the servo.
    assert len([p for p in model.channel_history(0) if p is not None]) == 3


def test_end_of_scripted_keys_turns_everything_off(tmp_path):
    rc, model, _ = run(tmp_path, iter(["+", "+"]))
    assert rc == 0 and all(model.pulse_us(ch) is None for ch in range(16))


def test_file_format_matches_the_contract(tmp_path):
    write_cal(tmp_path, center_us=1520, direction=-1, us_per_rad=600.5, min_us=700, max_us=2300,
              calibrated=1)
    cp = configparser.ConfigParser()
    cp.read(tmp_path / "servo_cal.ini")
    sec = cp["servo.fl_abd"]
    assert dict(sec) == {"channel": "0", "center_us": "1520", "direction": "-1",
                         "us_per_rad": "600.5", "min_us": "700", "max_us": "2300",
                         "calibrated": "1"}
    assert cp.sections() == [f"servo.{n}" for n in JOINT_NAMES]
    assert cp["servo.fl_hip"]["calibrated"] == "0"


def test_bad_oscillator_is_one_line(tmp_path, capsys):
    for bad in ("0", "25", "fast", "4e7"):
        with pytest.raises(SystemExit) as e:
            run(tmp_path, ["q"], extra=["--osc-hz", bad])
        err = capsys.readouterr().err
        assert e.value.code == 2 and "Traceback" not in err
        assert f"--osc-hz: {bad}: the PCA9685's oscillator runs 20e6..30e6 Hz" in err
    rc, model, _ = run(tmp_path, ["q"], extra=["--osc-hz", "26.3e6"])
    assert rc == 0 and model.prescale == 127


def test_missing_board_is_reported(tmp_path, capsys):
    bus = EmulatedSMBus(bus=1)
    bus.add(0x41, PCA9685(record=True))
    out = io.StringIO()
    rc = sc.main(["--file", str(tmp_path / "c.ini"), "--robot", ROBOT], keys=["q"], out=out,
                 bus=bus, sleep=no_sleep)
    assert rc == 1
    err = capsys.readouterr().err
    assert "PCA9685" in err and "0x40" in err and "bus 1" in err and "i2cscan" in err


@pytest.mark.parametrize("edit,needle", [
    # a rest pose outside its joint's limits, a doubled channel, a missing
    # key: the shared validator's messages (needsbot.core.robot.load_robot)
    (("[joint.fl_knee]", "rest_rad = ", "rest_rad = 0.5"), r"\[joint.fl_knee\] rest_rad: rest pose outside"),
    (("[joint.fr_abd]", "channel = ", "channel = 0"), r"\[joint.fr_abd\] channel: servo channel used by two"),
    (("[joint.rr_knee]", "upper_rad = ", None), r"\[joint.rr_knee\] upper_rad: a required key is missing"),
])
def test_a_bad_robot_ini_gives_the_shared_validators_error(tmp_path, capsys, edit, needle):
    section, key, replacement = edit
    lines, inside = [], False
    for line in open(ROBOT).read().splitlines():
        if line.startswith("["):
            inside = line.strip() == section
        if inside and line.startswith(key):
            if replacement is None:
                continue
            line = replacement
        lines.append(line)
    robot = tmp_path / "robot.ini"
    robot.write_text("\n".join(lines) + "\n")
    bus = EmulatedSMBus(bus=1)
    bus.add(0x40, PCA9685(record=True))
    rc = sc.main(["--file", str(tmp_path / "c.ini"), "--robot", str(robot)], keys=["q"],
                 out=io.StringIO(), bus=bus, sleep=no_sleep)
    err = capsys.readouterr().err
    assert rc == 1 and "Traceback" not in err
    assert err.startswith(f"error: {robot}: ")
    assert re.search(needle, err), err


def test_terminal_keys_from_a_pipe():
    keys = list(sc.terminal_keys(io.StringIO("+ +\n-cq")))
    assert keys == ["+", "+", "-", "c", "q", "eof"]
