"""Tests of needsbot.core.servo: servo_calibration.ini through the C key
table (the firmware's rules), what the writer writes reads back exactly,
joints nobody calibrated, the PCA9685 grid, counts and angles."""
import configparser
import math
import random
from dataclasses import replace
from pathlib import Path

import pytest

from needsbot.core.robot import JOINT_NAMES, load_robot
from needsbot.core.servo import (DEFAULT_CALIBRATION, OFF, PwmGrid, ServoCalibration,
                                 ServoConfigError, ServoJoint, calibration_text, prescale_for)

GOOD = Path(DEFAULT_CALIBRATION).read_text()


def test_example_loads():
    cal = ServoCalibration()
    assert cal.channels == list(range(12))
    assert cal.joint(3).direction == -1 and cal.joint(0).direction == 1
    assert cal.joint(2).center_us == 2100.0 and cal.joint(1).us_per_rad == 636.6
    # nominal values, the simulated servos' own, but measured on no robot
    assert cal.uncalibrated == list(JOINT_NAMES)


@pytest.mark.parametrize("text, match", [
    (GOOD[:GOOD.index("[servo.rr_knee]")], r"\[servo.rr_knee\]: section missing; fix"),
    (GOOD.replace("[servo.rr_knee]", "[servo.rr_kne]"),
     r"\[servo.rr_kne\] channel = 11: unknown joint; fix"),
    (GOOD.replace("us_per_rad = 636.6", "us_per_rad = fast", 1),
     r"\[servo.fl_abd\] us_per_rad = fast: bad value; fix"),
    (GOOD.replace("direction = 1", "direction = 2", 1),
     r"\[servo.fl_abd\] direction = 2: bad value; fix.*1 or -1"),
    # the firmware's rules: the pulse limits are required (no defaults),
    # keys are spelled as the firmware spells them
    (GOOD.replace("min_us = 600\n", "", 1), r"\[servo.fl_abd\] min_us: key missing; fix"),
    (GOOD.replace("max_us = 2400", "Max_us = 2400", 1), r"Max_us = 2400: unknown key; fix"),
    (GOOD.replace("channel = 1\n", "channel = 0\n", 1),
     r"\[servo.fl_hip\] channel: channel used twice"),
    (GOOD.replace("center_us = 1500", "center_us = 2450", 1),
     r"\[servo.fl_abd\] center_us: center_us outside min_us..max_us"),
    (GOOD.replace("\ncalibrated = 0\n", "\ncalibrated = yes\n", 1),
     r"\[servo.fl_abd\] calibrated = yes: bad value; fix.*calibrated 0 or 1"),
    (GOOD.replace("\ncalibrated = 0\n", "\n", 1),
     r"\[servo.fl_abd\] calibrated: key missing; fix.*1: calibrated on the robot"),
    ("[servo.fl_abd\n", r":1: '\[servo.fl_abd': a section header without '\]'; fix"),
])
def test_bad_files_named(tmp_path, text, match):
    path = tmp_path / "cal.ini"
    path.write_text(text)
    with pytest.raises(ServoConfigError, match=match) as e:
        ServoCalibration(path)
    assert str(path) in str(e.value)


def test_numbers_as_the_firmware_reads_them(tmp_path):
    """strtod's numbers (decimals, exponents) where the bring-up tool once
    took integers only; a key given twice is refused, as by the firmware
    (firmware/fw_ini.c), naming both lines."""
    path = tmp_path / "cal.ini"
    path.write_text(GOOD.replace("center_us = 1500", "center_us = 1.5025e3", 1)
                    .replace("min_us = 600\n", "min_us = 650.5 ; inline\n", 1))
    cal = ServoCalibration(path)
    assert cal.joint(0).center_us == 1502.5 and cal.joint(0).min_us == 650.5
    path.write_text(GOOD.replace("min_us = 600\n", "min_us = 700\nmin_us = 650.5\n", 1))
    with pytest.raises(ServoConfigError, match=r"cal.ini:\d+: \[servo.fl_abd\] min_us given "
                                               r"twice \(first at line \d+\).*; fix: remove"):
        ServoCalibration(path)
    with pytest.raises(FileNotFoundError, match="servo calibration not found; fix"):
        ServoCalibration(tmp_path / "missing.ini")


def test_grid():
    g = PwmGrid(frame_hz=50.0)
    assert g.prescale == prescale_for(25e6, 50.0) == 121
    assert g.frame_us == pytest.approx(19988.48, abs=1e-9)
    assert g.count(1500.0) == 307 and g.count(30000.0) == 4095 and g.count(-5.0) == 0
    assert g.us(307) == g.frame_us * 307 / 4096 and g.us(OFF) == 0.0
    assert PwmGrid(26.3e6, frame_hz=50.0).prescale == 127
    with pytest.raises(ValueError, match="prescale 3..255"):
        PwmGrid(prescale=2)


def test_counts_and_angles_inside_the_limits():
    robot = load_robot()
    cal = ServoCalibration()
    g = PwmGrid(frame_hz=robot.control_hz)
    step = g.frame_us / 4096 / 636.6
    t = [q + 0.013 for q in robot.rest]
    t[4] = float("nan")
    t[7] = 50.0
    counts = cal.counts(g, robot, t)
    assert counts[12:] == [OFF] * 4
    q = cal.angles(g, counts)
    for j in range(12):
        want = robot.rest[j] if j == 4 else robot.upper[j] if j == 7 else t[j]
        assert abs(q[j] - want) <= 0.5 * step + 1e-12, j
    counts[cal.channels[5]] = OFF
    assert math.isnan(cal.angles(g, counts)[5])


def random_joints(rng):
    """Twelve valid joints with values of every kind the file holds: whole
    numbers, fractions, doubles with 17 significant digits."""
    joints = []
    for j in range(12):
        lo = rng.choice([400.0, 600, rng.uniform(400, 1400)])
        hi = rng.choice([2600.0, 2400, rng.uniform(lo + 1, 2600)])
        centre = rng.choice([lo, hi, round(rng.uniform(lo, hi)), rng.uniform(lo, hi)])
        joints.append(ServoJoint(j, centre, rng.choice([1, -1]),
                                 rng.choice([636.6, 1.0, 5000.0, rng.uniform(1, 5000)]),
                                 lo, hi, rng.choice([0, 1])))
    return joints


def test_written_calibrations_read_back_exactly(tmp_path):
    """calibration_text -> file -> the C key table: every key of every
    joint is the same double (strtod of what Python wrote)."""
    rng = random.Random(9685)
    path = tmp_path / "cal.ini"
    for _ in range(200):
        joints = random_joints(rng)
        path.write_text(calibration_text(joints))
        back = ServoCalibration(path)
        assert back.joints == joints
        assert back.uncalibrated == [n for n, s in zip(JOINT_NAMES, joints) if not s.calibrated]
        assert ServoCalibration.from_joints(joints, "x").joints == joints
    # the layout: every section, the keys in the C table's order
    cp = configparser.ConfigParser()
    cp.read(path)
    assert cp.sections() == [f"servo.{n}" for n in JOINT_NAMES]
    assert list(cp["servo.fl_abd"]) == ["channel", "center_us", "direction", "us_per_rad",
                                        "min_us", "max_us", "calibrated"]
    # whole numbers are written as such, and the joints still to do are named
    text = calibration_text([replace(s, center_us=1520.0, calibrated=1) for s in joints])
    assert "center_us = 1520\n" in text and "not calibrated yet" not in text
    text = calibration_text([replace(s, calibrated=int(j in (2, 7))) for j, s in enumerate(joints)])
    assert "; not calibrated yet: fl_abd fl_hip fr_abd" in text


@pytest.mark.parametrize("change, match", [
    ({"min_us": 2500.0}, r"^where: \[servo.fl_hip\] min_us: min_us >= max_us"),
    ({"center_us": 2700.0}, r"^where:\d+: \[servo.fl_hip\] center_us = 2700: bad value"),
    ({"channel": 0}, r"^where: \[servo.fl_hip\] channel: channel used twice"),
    ({"direction": 0}, r"^where:\d+: \[servo.fl_hip\] direction = 0: bad value"),
])
def test_nothing_written_that_the_firmware_refuses(change, match):
    joints = ServoCalibration().joints
    joints[1] = replace(joints[1], **change)
    with pytest.raises(ServoConfigError, match=match):
        ServoCalibration.from_joints(joints, "where")
    with pytest.raises(ValueError, match="12 joints, got 11"):
        calibration_text(joints[:11])


def test_nominal_joint():
    assert ServoJoint.nominal(2, -2.0, 0.0) == ServoJoint(2, 1500.0, 1, 636.6, 400.0, 1500.0, 0)
    robot = load_robot()
    joints = [ServoJoint.nominal(robot.channels[j], robot.lower[j], robot.upper[j])
              for j in range(12)]
    cal = ServoCalibration.from_joints(joints, "nominal")
    assert cal.uncalibrated == list(JOINT_NAMES)
    for j, s in enumerate(joints):
        assert s.min_us <= s.us(robot.rest[j]) <= s.max_us
    with pytest.raises(ValueError, match="channel 16"):
        ServoJoint.nominal(16, -1.0, 1.0)
    with pytest.raises(ValueError, match="lower <= upper"):
        ServoJoint.nominal(0, 1.0, -1.0)


def test_joint_pulse_and_angle():
    s = ServoJoint(3, 1500.0, -1, 636.6, 600.0, 2400.0, 1)
    assert s.us(0.5) == 1500.0 - 636.6 * 0.5
    assert s.angle(1500.0 - 636.6 * 0.5) == pytest.approx(0.5, abs=1e-15)
    assert s.us(-5.0) == 2400.0 and s.us(5.0) == 600.0
