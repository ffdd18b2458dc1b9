"""needsbot baseline report (no PyTorch needed) and `needsbot baseline ppo`
without its extra (one line saying how to install it)."""
import json
import sys

import numpy as np
import pytest

from needsbot.cli import main as needsbot_main
from needsbot.trainer import baseline_report as br
from needsbot.trainer import experiment as ex


def _ppo_folder(d, success, steps_each):
    """A run folder as `needsbot baseline ppo` writes it (episodes, summary, eval)."""
    n = len(success)
    ex.write_csv(d / "episodes.csv", {"episode": range(n), "success": success,
                                      "fell": [1 - s for s in success], "actions": [10] * n,
                                      "steps": [steps_each] * n, "final_x": [0.1] * n})
    ex.write_json(d / "eval" / "evaluation.json", {"episodes": 4, "successes": 3, "falls": 1})
    ex.write_json(d / "summary.json", {"cpu_s": 2.0 * n})


def test_first_reach_counts_steps_to_first_and_to_90_percent():
    run = {"success": np.array([0, 0, 1, 0, 1, 1, 1, 1], bool),
           "steps": np.cumsum([5] * 8), "time": np.arange(1, 9, dtype=float)}
    r = br.first_reach(run, window=4)
    assert r["first_steps"] == 15 and r["first_time"] == 3
    assert r["goal_steps"] == 40 and r["goal_time"] == 8        # episodes 4..7: 4 of 4
    never = br.first_reach(dict(run, success=np.zeros(8, bool)), window=4)
    assert never["first_steps"] is None and never["goal_steps"] is None


def test_report_of_compare_and_ppo_folders(tmp_path):
    assert needsbot_main(["compare", "cartpole", "--seeds", "2", "--episodes", "150",
                          "--no-plots", "--no-progress", "--out", str(tmp_path / "cmp")]) == 0
    for seed in range(2):
        _ppo_folder(tmp_path / "ppo" / f"ppo-discrete-seed{seed}", [0] * 5 + [1] * 20, 30)
    out = tmp_path / "rep"
    assert needsbot_main(["baseline", "report", "--task", "cartpole", "--window", "10",
                          "--out", str(out),
                          "--learner", f"needs learning={tmp_path / 'cmp' / 'runs'}:nl",
                          "--learner", f"Q-learning={tmp_path / 'cmp' / 'runs'}:ql",
                          "--learner", f"PPO={tmp_path / 'ppo'}:ppo"]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert list(s["learners"]) == ["needs learning", "Q-learning", "PPO"]
    ppo = s["learners"]["PPO"]
    assert ppo["first_steps"]["mean"] == 6 * 30 and ppo["first_time"]["mean"] == 12.0
    assert ppo["goal_steps"]["mean"] == 14 * 30      # episodes 4..13: 9 of 10
    assert ppo["greedy"]["success_rate"]["mean"] == 0.75
    assert ppo["falls"]["mean"] == 5
    nl = s["learners"]["needs learning"]
    actions = [np.loadtxt(tmp_path / "cmp" / "runs" / f"nl-seed{i}" / "episodes.csv",
                          delimiter=",", skiprows=1, usecols=2).sum() for i in range(2)]
    assert nl["total_steps"]["mean"] == pytest.approx(np.mean(actions))
    assert nl["greedy"]["source"] == "training, last 10 episodes"
    assert (out / "success_vs_steps.png").stat().st_size > 1000
    md = (out / "report.md").read_text()
    assert "steps to 90% success" in md and "| PPO | 2 |" in md


def test_report_names_a_learner_without_runs(tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        needsbot_main(["baseline", "report", "--task", "cartpole", "--out", str(tmp_path / "o"),
                       "--learner", f"PPO={tmp_path}:ppo"])
    assert e.value.code == 2 and "--learner 'PPO': no run folders" in capsys.readouterr().err


def test_baseline_ppo_without_its_extra_says_how_to_install_it(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "stable_baselines3", None)
    with pytest.raises(SystemExit) as e:
        needsbot_main(["baseline", "ppo", "--task", "cartpole", "--budget", "100",
                       "--out", str(tmp_path / "o")])
    msg = str(e.value)
    assert "needs Stable-Baselines3 and PyTorch" in msg and "pip install " in msg
    assert "'needsbot[baselines]'" in msg and "\n" not in msg
    assert not (tmp_path / "o").exists()


def test_leg_actions_act_exactly_as_needs_learning_does():
    """PPO's leg mode (a Discrete action applied by needsbot.core's primitive
    set on the registered env) gives the trajectory the trainer's own task
    gives for the same primitives."""
    from needsbot.trainer import baseline_ppo as bp
    from needsbot.trainer import quadruped as tq

    prims_seq = np.random.default_rng(3).integers(0, 8, 12)
    # the leg set on robot.ini's robot and the registered env's simulator
    task = tq.Task(tq.default_settings(max_actions=12, primitives="leg", robots="none",
                                       stand_anchors=False, gyro_mean_rate=False,
                                       imu_noise_floor=False))
    targets = np.array(task.robot.rest)
    task.env.reset(seed=5)
    want = []
    for p in prims_seq:
        targets = task.prims.apply(int(p), targets)
        want.append(task.env.step(targets)[0])
    task.close()
    env, per_action = bp.make_env({"task": "quadruped", "actions": "leg", "max_actions": 12,
                                   "seed": 5})
    assert per_action == 4 and env.action_space.n == 8
    env.reset(seed=5)
    got = [env.step(int(p))[0] for p in prims_seq]
    env.close()
    assert np.array_equal(np.array(want), np.array(got))
