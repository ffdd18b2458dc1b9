"""SITL: the firmware binary (build/firmware/host/needsbotd) against the
bridge (sim/sitl/bridge.py) in lockstep.

* protocol, lockstep, decoding and safety against the kinematic stand-in;
* the PyBullet robot: a policy trained by the trainer (fixtures/) walks
  forward without falling; its distance and speed against ``trainer
  evaluate`` on the same policy, decision by decision;
* golden trace: what the trainer's controller sensed at each decision,
  replayed into the firmware, gives the same decisions as the trainer made.
"""
from __future__ import annotations

import configparser
import csv
import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

from needsbot.core.servo import ServoCalibration
from needsbot.sim.sitl.bridge import Bridge, EnvBody, StandInBody, run_firmware

ROOT = Path(__file__).resolve().parents[2]
FIRMWARE = ROOT / "build" / "firmware" / "host" / "needsbotd"
CAL = ROOT / "shared" / "servo_calibration.ini"


def write_config(path: Path, policy: Path, task: Path, extra: str = "") -> Path:
    """The SITL config with extra's keys (INI text) over the defaults, each
    section once (the firmware refuses a section or key given twice)."""
    cfg = configparser.ConfigParser(interpolation=None)
    cfg.read_string(f"""[bus]
i2c = stdio
range_sensor = vl53l0x
[loop]
bias_s = 0.2
log_interval_s = 1000
[safety]
rest_hold_s = 0.1
[paths]
robot = {ROOT}/shared/robot.ini
calibration = {CAL}
imu = {ROOT}/shared/imu.ini
policy = {policy}
task = {task}
checkpoint = {path.parent}/checkpoint.nlp
[learn]
growth_source = range
""")
    cfg.read_string(extra)
    with open(path, "w") as f:
        cfg.write(f)
    return path


def read_csv(path: Path):
    with open(path) as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def firmware():
    assert FIRMWARE.exists(), "build the firmware first: make firmware"
    return FIRMWARE


@pytest.fixture(scope="module")
def robot():
    from needsbot.core.robot import load_robot
    return load_robot()


# Walking leg-set policies trained by the trainer (docs/results/quadruped/
# runs/nl-seed{1,2,3}: 200 needs-learning episodes each on the default env,
# firmware sensors and PWM steps), each with the policy.ini it was trained
# with: the first three seeds whose greedy `trainer evaluate` walks forward
# (seed 0's walks backward), not chosen by their SITL result.
FIXTURES = ROOT / "tests" / "firmware" / "fixtures"
# nl-heading-seed2: a policy with the heading in its state (heading_bins 3,
# opt-in): `needsbot train quadruped --episodes 200 --seed 2 --heading-bins
# 3` with the feet anchored and the mean-rate gyro (--stand-anchors
# --gyro-mean-rate), on the branch that added the heading before the
# simulated IMU's chip noise floor existed (10/10, 0.105 m/s, 5.5 %
# sideways in `trainer evaluate`), so the decisions compared include the
# heading's bin.  Its policy.ini [trainer] section switches the three
# simulator options on for these tests: the noise floor too, since with
# anchored feet the standing robot's samples repeat and the firmware's
# frozen-data check stops the SITL start-up without it.
# nl-gait-seed1: the default since issue 10, `make train`'s policy
# (docs/results/quadruped/gait/runs/nl-seed1: the gait set, whose
# primitives move the targets every tick, the heading in its state and its
# basic need, trained across robots.ini [robot.random]); compared here on
# robot.ini's robot.
WALK_POLICIES = tuple(sorted(FIXTURES.glob("nl-*/policy.nlp")))


@pytest.fixture(scope="module")
def trained():
    """A trained policy (policy.ini beside it): $NEEDSBOT_SITL_POLICY if
    set, else the first fixture (nl-gait-seed1, the default's)."""
    if os.environ.get("NEEDSBOT_SITL_POLICY"):
        return Path(os.environ["NEEDSBOT_SITL_POLICY"]).resolve()
    return WALK_POLICIES[0]


def standin_policy(tmp_path: Path):
    """The unit tests' fixture policy (8 leg primitives) and its task .ini."""
    p = ROOT / "build" / "firmware" / "host" / "tmp" / "policy_leg.nlp"
    t = ROOT / "build" / "firmware" / "host" / "tmp" / "task_leg.ini"
    assert p.exists() and t.exists(), "run make test-firmware-unit first"
    return p, t


# ---- the bridge's chips (needsbot.chips, tests/chips) ------------------------------

def test_bridge_transfers_reach_the_chips_on_its_clock():
    """XFER handling: the models answer, a silent address is ENXIO, and the
    IMU samples on the bridge's time (a TICK moves it)."""
    b = Bridge(StandInBody([0.0] * 12, ServoCalibration(CAL)), ServoCalibration(CAL),
               range_addr=0x29)
    assert b.handle("XFER 2 W68:75 R68:1") == "OK 68"
    assert b.handle("XFER 1 W50:00") == "ERR 6"                  # ENXIO
    assert b.handle("XFER 1 W40:fe79") == "OK"                   # asleep: prescale taken
    assert b.handle("XFER 2 W40:fe R40:1") == "OK 79"
    assert b.handle("XFER 2 W29:c0 R29:1") == "OK ee"
    b.handle("XFER 1 W68:6b01")                                  # wake (8 kHz sampling)
    first = b.handle("XFER 2 W68:3b R68:14")
    b.body.tilt_override = 0.3
    b.body.step([0] * 16, 0.02)                                  # the body rolls while
    b._load_imu()                                                # the bridge's time stands:
    assert b.handle("XFER 2 W68:3b R68:14") == first             # the same sample period
    assert b.handle("TICK 20000000") == "OK 20000000"
    assert b.handle("XFER 2 W68:3b R68:14") != first             # a new one


# ---- stand-in body: protocol, lockstep, decoding, safety ---------------------------

def test_standin_lockstep_and_decoding(firmware, robot, tmp_path):
    policy, task = standin_policy(tmp_path)
    cfg = write_config(tmp_path / "sitl.ini", policy, task, "[loop]\nmax_ticks = 300\n")
    runs = []
    for i in range(2):
        trace: list = []
        body = StandInBody(robot.rest, ServoCalibration(CAL))
        res = run_firmware(firmware, cfg, body, ServoCalibration(CAL), range_addr=0x29,
                           trace=trace,
                           extra_args=["--log-csv", str(tmp_path / f"fw{i}.csv")],
                           log_path=tmp_path / f"fw{i}.log")
        runs.append((res, trace))
    res, trace = runs[0]
    assert res["exit_code"] == 0, (tmp_path / "fw0.log").read_text()[-2000:]
    assert res["bye"] == "tick limit reached"
    # one TICK per firmware tick: 300 ticks + the rest-pose hold (0.1 s)
    fw = read_csv(tmp_path / "fw0.csv")
    assert res["ticks"] == len(fw)
    assert res["ticks"] >= 300
    # decoded targets are within the joint limits (1 PWM step = 0.008 rad)
    on = [row for row in trace if row["pwm_on"]]
    assert len(on) > 250
    for row in on:
        for j in range(12):
            q = row[f"q{j}"]
            assert robot.lower[j] - 0.008 <= q <= robot.upper[j] + 0.008
    # the first commanded pose is the rest pose, within one PWM step
    for j in range(12):
        assert abs(on[0][f"q{j}"] - robot.rest[j]) < 0.008
    # PWM off at the end (after the last tick)
    assert res["pwm_off_at_end"]
    # lockstep: no wall clock, so two runs are identical
    assert runs[0][1] == runs[1][1]
    fw1 = read_csv(tmp_path / "fw1.csv")
    assert [(r["key"], r["prim"]) for r in fw] == [(r["key"], r["prim"]) for r in fw1]


class TippingBody(StandInBody):
    """Rolls onto its side from tick `at`."""

    def __init__(self, rest, at):
        super().__init__(rest, ServoCalibration(CAL))
        self.at = at
        self.n = 0

    def step(self, targets, dt):
        self.n += 1
        if self.n >= self.at:
            self.tilt_override = min(1.3, 0.05 * (self.n - self.at))
        super().step(targets, dt)


def test_standin_tilt_safe_stop(firmware, robot, tmp_path):
    policy, task = standin_policy(tmp_path)
    cfg = write_config(tmp_path / "sitl.ini", policy, task,
                       "[loop]\nmax_ticks = 3000\n[safety]\ntilt_limit_deg = 30\n")
    trace: list = []
    body = TippingBody(robot.rest, at=120)
    res = run_firmware(firmware, cfg, body, ServoCalibration(CAL), range_addr=0x29, trace=trace,
                       log_path=tmp_path / "fw.log")
    log = (tmp_path / "fw.log").read_text()
    assert res["exit_code"] == 3, log[-2000:]
    assert res["bye"] == "tilt beyond the limit"
    assert "safe stop: tilt beyond the limit" in log
    assert res["ticks"] < 300
    # rest pose held, then PWM off
    on = [row for row in trace if row["pwm_on"]]
    for j in range(12):
        assert abs(on[-1][f"q{j}"] - robot.rest[j]) < 0.008
    assert res["pwm_off_at_end"]


def test_bridge_rejects_other_protocol_version():
    body = StandInBody([0.0] * 12, ServoCalibration(CAL))
    b = Bridge(body, ServoCalibration(CAL))
    assert b.handle("HELLO needsbot-sitl 2").startswith("ERR")
    assert b.handle("HELLO needsbot-sitl 1") == "OK needsbot-sitl 1"
    assert b.handle("XFER 2 W55:00 R55:1") == "ERR 6"      # no device: ENXIO
    assert b.handle("XFER 2 W68:75 R68:1") == "OK 68"      # WHO_AM_I
    assert b.handle("TICK 20000000") == "OK 20000000"


# ---- the PyBullet robot: firmware vs trainer evaluate -------------------------------

# The firmware's start-up as the trainer runs it (the controller's
# rest_hold_s, bias_s: the firmware's defaults).
ENV_REST_HOLD_S, ENV_BIAS_S = 0.5, 1.0


def sitl_env_run(firmware, policy, tmp_path, actions, extra="", runner=(), seed=0):
    """The firmware on the PyBullet robot for `actions` primitives after
    its start-up (rest hold + gyro bias at rest, as the env's reset runs
    it); returns (result, bridge trace, firmware CSV rows, index of the
    first decision row, forward distance of the RUN phase in m)."""
    ticks_per_action = read_task_ticks(policy.parent / "policy.ini")
    cfg = write_config(tmp_path / "sitl.ini", policy, policy.parent / "policy.ini",
                       f"[learn]\nepisode_actions = 100000\nsuccess_distance_m = 100\n"
                       f"[loop]\nbias_s = {ENV_BIAS_S!r}\n"
                       f"[safety]\nrest_hold_s = {ENV_REST_HOLD_S!r}\n" + extra)
    trace: list = []
    # the env's seed (its IMU's chip noise with imu_noise_floor) and the
    # simulator options the policy was trained with (its [trainer] section)
    body = EnvBody(seed=seed, **policy_sim_options(policy))
    lead = round(ENV_REST_HOLD_S * 50) + round(ENV_BIAS_S * 50)   # start-up ticks
    res = run_firmware(firmware, cfg, body, ServoCalibration(CAL), range_addr=0x29,
                       trace=trace, extra_args=["--max-ticks", str(lead + actions * ticks_per_action),
                                   "--log-csv", str(tmp_path / "fw.csv")],
                       log_path=tmp_path / "fw.log", runner=runner)
    body.close()
    assert res["exit_code"] == 0, (tmp_path / "fw.log").read_text()[-3000:]
    fw = read_csv(tmp_path / "fw.csv")
    # fw[i] is firmware tick i, run after the bridge's TICK i+1; trace[i] is
    # the body after that TICK, so tick i sees trace[i].  The first decision
    # (tick `lead`) sees trace[lead]; the last primitive's last tick moves
    # the body to trace[lead + actions * ticks], where the trainer's last
    # env.step reads its x.  (A row logs the phase after its tick: the last
    # start-up tick's row already says RUN.)
    first = lead
    assert fw[first - 2]["phase"] == "0" and fw[first - 1]["decided"] == "0"
    assert fw[first]["decided"] == "1"
    end = first + actions * ticks_per_action
    assert fw[end - 1]["phase"] == "1"
    dist = trace[end]["x"] - trace[first]["x"]
    return res, trace, fw, first, dist


def test_sitl_runs_trained_policy(firmware, trained, robot, tmp_path):
    """The firmware binary runs a trainer policy on the simulated robot in
    lockstep: every decision made, never a joint beyond its limits, no
    fall, forward walking (the fixture policies walk ~0.1 m/s in `trainer
    evaluate`: > 0.5 m in 200 primitives = 16 s), rest pose then PWM off
    at the end."""
    res, trace, fw, first, dist = sitl_env_run(firmware, trained, tmp_path, 200)
    decided = [r for r in fw if r["decided"] == "1"]
    assert len(decided) == 200
    assert not any(r["fell"] for r in trace), "the robot fell in SITL"
    for row in trace:
        if row["pwm_on"]:
            for j in range(12):
                assert robot.lower[j] - 0.008 <= row[f"q{j}"] <= robot.upper[j] + 0.008
    assert res["pwm_off_at_end"]
    assert dist > 0.5, f"the firmware did not walk the robot forward: {dist:.3f} m in 16 s"


def policy_sim_options(policy: Path):
    """The simulator options policy.ini's [trainer] section records (off for
    one written before they existed)."""
    from needsbot.core.robot import load_robot
    from needsbot.core.task import read_task_ini
    from needsbot.trainer.quadruped import sim_options_ini
    _, _, extra = read_task_ini(policy.parent / "policy.ini", load_robot())
    return sim_options_ini(extra.get("trainer", {}))


def trainer_episode(policy: Path, max_actions: int = 300, env_seed: int = 0):
    """The trainer's own episode loop (needsbot.trainer.quadruped.run_episode,
    the settings of policy.ini, env seed 0, no noise), recording at every
    decision: the primitive, the state key, what the controller sensed
    (roll, pitch, rates, progress, heading) and the joint targets the counts it then
    wrote stand for (what the servos are sent, before their dead band)."""
    from needsbot.trainer.evaluate import load_agent
    from needsbot.trainer.quadruped import Task, default_settings, run_episode, sim_options_ini
    from needsbot.core.robot import load_robot
    from needsbot.core.task import read_task_ini
    settings = policy.parent / "policy.ini"
    agent, algo = load_agent(policy)
    sensing, prims, extra = read_task_ini(settings, load_robot())
    tr = extra.get("trainer", {})
    s = default_settings(algo=algo, primitives=prims.name, max_actions=max_actions,
                         imu_noise=0.0, seed=0, robots="none",
                         servo_calibration=tr.get("servo_calibration", "default"),
                         **sim_options_ini(tr))
    s["ticks"] = prims.ticks
    for k, v in sensing.settings().items():   # the policy's sensing, not the
        if k in s:                            # trainer's defaults of today
            s[k] = v
    task = Task(s, agent)
    ctl, body = task.env.controller, task.env.body
    c = ctl.c
    rec = {"prims": [], "keys": [], "obs": [], "sent": []}
    decide = ctl.decide

    def recording_decide():
        obs = (c.obs.roll, c.obs.pitch, *c.obs.rate, c.obs.progress_m, c.obs.heading)
        prim = decide()
        rec["prims"].append(int(prim))
        rec["keys"].append(int(c.key))
        rec["obs"].append(obs)
        rec["sent"].append(body.calibration.angles(body.grid, list(ctl.counts)))
        return prim

    ctl.decide = recording_decide
    row = run_episode(task, agent, algo, env_seed=env_seed)
    task.close()
    return rec, row


def test_sitl_walk_matches_evaluate(firmware, tmp_path):
    """Firmware in SITL vs `trainer evaluate`, same policy, same env seed and
    initial state, same number of primitives: distance and speed within 5%,
    no falls, for each fixture policy ($NEEDSBOT_SITL_POLICY: that one).

    The trainer runs the firmware's controller (shared/nl_ctl.c: the
    start-up, the IMU path on MPU counts, VL53L0X millimetres, the PCA9685's
    counts) on the same body, so beyond the 5% the test checks where a
    difference would come from: every decision the same primitive and state
    key, the attitude the firmware logged at each decision the trainer's (to
    the CSV's 1e-6), and the servo targets the bridge decoded from the
    firmware's counts the ones the trainer's counts stand for, exactly."""
    from needsbot.trainer.evaluate import evaluate
    if os.environ.get("NEEDSBOT_SITL_POLICY"):
        policies = [Path(os.environ["NEEDSBOT_SITL_POLICY"]).resolve()]
    else:
        policies = list(WALK_POLICIES)
    summary = {}
    for policy in policies:
        out = tmp_path / policy.parent.name
        out.mkdir()
        ev = evaluate(policy, episodes=1, max_actions=300, out=out / "eval", gif=False,
                      plot=False, progress=False)
        e0 = ev["per_episode"][0]
        actions = int(e0["actions"])
        ticks = read_task_ticks(policy.parent / "policy.ini")
        t = actions * ticks / 50.0
        assert abs(t - e0["time_s"]) < 1e-6
        # the same env seed as evaluate's episode (the chip noise of the
        # simulated IMU is drawn from it)
        seed = int(ev["seed_base"])
        res, trace, fw, first, dist = sitl_env_run(firmware, policy, out, actions, seed=seed)
        fell = any(r["fell"] for r in trace[:first + actions * ticks + 1])
        summary[policy.parent.name] = {
            "evaluate": {"distance_m": e0["distance_m"], "time_s": e0["time_s"],
                         "speed_m_s": e0["speed_m_s"], "fell": bool(e0["fell"])},
            "sitl": {"distance_m": dist, "time_s": t, "speed_m_s": dist / t, "fell": fell},
            "distance_ratio": dist / e0["distance_m"]}

        # where a difference would come from, decision by decision
        rec, _ = trainer_episode(policy, env_seed=seed)
        assert len(rec["prims"]) == actions
        dec = [r for r in fw if r["decided"] == "1"][:actions]
        fw_prims = [int(r["prim"]) for r in dec]
        diff = next((i for i in range(actions) if fw_prims[i] != rec["prims"][i]), None)
        assert diff is None, (f"{policy.parent.name}: decision {diff} of {actions} differs: "
                              f"firmware {fw_prims[diff]}, trainer {rec['prims'][diff]}")
        assert [int(r["key"]) for r in dec] == rec["keys"]
        for i, r in enumerate(dec):
            o = rec["obs"][i]
            assert abs(float(r["roll"]) - o[0]) < 1.5e-6 and \
                abs(float(r["pitch"]) - o[1]) < 1.5e-6, (policy.parent.name, i, r, o[:2])
        # the targets the servos got during primitive k: the counts the
        # trainer's controller wrote, sent[k]; the bridge decoded the counts
        # the firmware wrote on decision k's tick at the next TICK,
        # trace[first + 1 + k * ticks]
        for k in range(actions):
            q = trace[first + 1 + k * ticks]
            assert [q[f"q{j}"] for j in range(12)] == rec["sent"][k], k
    (tmp_path / "compare.json").write_text(json.dumps(summary, indent=1))
    print(json.dumps(summary))
    for name, c in summary.items():
        e, f = c["evaluate"], c["sitl"]
        assert not e["fell"] and not f["fell"], (name, c)
        assert e["distance_m"] > 0.2, f"{name}: the trained policy does not walk: {c}"
    bad = {name: round(c["distance_ratio"], 4) for name, c in summary.items()
           if abs(c["sitl"]["distance_m"] - c["evaluate"]["distance_m"])
           > 0.05 * abs(c["evaluate"]["distance_m"])
           or abs(c["sitl"]["speed_m_s"] - c["evaluate"]["speed_m_s"])
           > 0.05 * abs(c["evaluate"]["speed_m_s"])}
    assert not bad, f"SITL/evaluate distance beyond 5%: {bad}; {summary}"


# The Pi binaries under qemu-user (no threads in the firmware: its stdio
# pipe bus runs under qemu, unlike the unit tests' threaded bridge).
CROSS = {
    "aarch64": ("qemu-aarch64", "-L", "/usr/aarch64-linux-gnu"),
    "armhf": ("qemu-arm", "-L", "/usr/arm-linux-gnueabihf"),
}


@pytest.mark.parametrize("arch", sorted(CROSS))
def test_sitl_pi_binary_walks_like_the_host_binary(firmware, trained, tmp_path, arch):
    """The binary `make flash` installs, for each Pi architecture, run under
    qemu-user on the PyBullet robot: the same log (attitude, progress, x,
    state keys, primitives, tick by tick) and the same distance as the host
    build, so the Pi runs the decisions the trainer made."""
    binary = ROOT / "build" / "firmware" / arch / "needsbotd"
    assert binary.exists(), f"build it first: make firmware-{arch}"
    actions = 60
    runs = {}
    for name, fw, runner in (("host", firmware, ()), (arch, binary, CROSS[arch])):
        out = tmp_path / name
        out.mkdir()
        runs[name] = sitl_env_run(fw, trained, out, actions, runner=runner)
    _, _, fw_host, first, d_host = runs["host"]
    _, _, fw_pi, _, d_pi = runs[arch]
    assert d_pi == d_host and d_host > 0.2
    cols = ("tick", "phase", "roll", "pitch", "rate_x", "rate_y", "rate_z", "progress_m",
            "x0", "x1", "key", "prim", "decided")
    assert [[r[c] for c in cols] for r in fw_pi] == [[r[c] for c in cols] for r in fw_host]


def read_task_ticks(path: Path) -> int:
    import configparser
    cp = configparser.ConfigParser(interpolation=None)
    cp.read(path)
    return int(cp["primitives"]["ticks"])


# ---- golden trace ---------------------------------------------------------------------

def test_golden_trace_same_decisions(firmware, trained, tmp_path):
    rec, _ = trainer_episode(trained)
    settings = trained.parent / "policy.ini"
    n = len(rec["prims"])
    # a whole walk to the goal: 1 m is 38 decisions of the gait fixture
    # (0.165 m/s, 160 ms each), 64 of the leg-set nl-seed1
    assert n >= 30
    replay = tmp_path / "obs.csv"
    with open(replay, "w") as f:
        f.write("roll,pitch,rate_x,rate_y,rate_z,progress_m,heading\n")
        for o in rec["obs"]:         # what the controller sensed at each decision
            f.write(",".join(repr(float(v)) for v in o) + "\n")
    # success_distance_m: the trainer's episode ends on the simulator's
    # truth; the firmware's own progress must not end it earlier
    cfg = write_config(tmp_path / "replay.ini", trained, settings,
                       "[learn]\nepisode_actions = 1000\nsuccess_distance_m = 100\n")
    r = subprocess.run([str(firmware), "--config", str(cfg), "--replay", str(replay),
                        "--log-csv", str(tmp_path / "fw.csv")], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-2000:]
    fw = [row for row in read_csv(tmp_path / "fw.csv") if row["decided"] == "1"]
    fw_prims = [int(row["prim"]) for row in fw]
    assert len(fw_prims) == n
    first_diff = next((i for i in range(n) if fw_prims[i] != rec["prims"][i]), None)
    assert first_diff is None, (f"decision {first_diff} differs: firmware "
                                f"{fw_prims[first_diff]} trainer {rec['prims'][first_diff]}")
    # and the same state keys: the shared nl_quad sensing on the same inputs
    assert [int(row["key"]) for row in fw] == rec["keys"]
