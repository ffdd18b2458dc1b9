"""``needsbot``: the one command for everything a user runs.

Each subcommand is a module with ``main(argv) -> int``; this file
only dispatches, so ``needsbot COMMAND --help`` shows the command's own
typed options.  Modules are imported on use: ``needsbot imu`` on a Pi
never loads PyBullet.
"""
from __future__ import annotations

import importlib
import sys
from typing import Dict, List, Optional, Tuple

# group -> [(command, module, one line)]; "train", "compare", "sweep" and
# "baseline" take a second word (the task, the learner).
COMMANDS: Dict[str, List[Tuple[str, str, str]]] = {
    "experiments (simulation)": [
        ("train quadruped", "needsbot.trainer.quadruped",
         "train one learner on the PyBullet quadruped (make train runs this)"),
        ("train cartpole", "needsbot.trainer.cartpole",
         "train one learner on the paper's cart-pole task"),
        ("evaluate", "needsbot.trainer.evaluate",
         "run a quadruped policy greedily and measure its gait"),
        ("compare quadruped", "needsbot.trainer.compare_quadruped",
         "needs learning vs Q-learning over many seeds, with plots"),
        ("compare cartpole", "needsbot.trainer.compare_cartpole",
         "the same on cart-pole"),
        ("sweep cartpole", "needsbot.trainer.sweep_cartpole",
         "run a sweep spec (TOML) of cart-pole configurations"),
        ("sweep quadruped", "needsbot.trainer.sweep_quadruped",
         "the same on the quadruped"),
        ("baseline ppo", "needsbot.trainer.baseline_ppo",
         "train and evaluate Stable-Baselines3's PPO (pip install '.[baselines]')"),
        ("baseline report", "needsbot.trainer.baseline_report",
         "needs learning, Q-learning and PPO in the same environment steps"),
        ("sitl", "needsbot.sim.sitl.bridge",
         "run the firmware binary against the simulated robot (SITL)"),
        ("onrobot", "needsbot.trainer.onrobot",
         "on-robot learning in SITL: the firmware's --learn, one run per episode"),
    ],
    "bring-up on the robot (I2C; --emulate runs without hardware)": [
        ("i2cscan", "needsbot.tools.i2cscan",
         "list the devices on an I2C bus and name the known ones"),
        ("imu", "needsbot.tools.imu",
         "find the MPU-6050/6500/9250, imu.ini, --calibrate, live roll/pitch/yaw"),
        ("mag-cal", "needsbot.tools.mag_cal",
         "MPU-9250 magnetometer hard-iron offsets (turn the robot) -> imu.ini"),
        ("servo-cal", "needsbot.tools.servo_cal",
         "interactive servo calibration -> servo_calibration.ini"),
        ("policy", "needsbot.tools.policy", "inspect a policy file, or diff two"),
        ("plot", "needsbot.tools.plot",
         "training curves of a run folder, or a firmware log"),
    ],
}
_TABLE = {name: module for group in COMMANDS.values() for name, module, _ in group}
_TASKED = sorted({name.split()[0] for name in _TABLE if " " in name})


def usage() -> str:
    lines = ["usage: needsbot COMMAND [options]", ""]
    for group, cmds in COMMANDS.items():
        lines.append(group + ":")
        lines += [f"  {name:19s} {what}" for name, _, what in cmds]
        lines.append("")
    lines.append("needsbot COMMAND --help shows a command's options.")
    return "\n".join(lines)


def resolve(argv: List[str]) -> Tuple[Optional[str], List[str], str]:
    """(module, the command's own arguments, the command's name) for argv,
    or (None, [], message) when argv names no command."""
    if argv[0] in _TASKED:
        tasks = sorted(n.split()[1] for n in _TABLE if n.split()[0] == argv[0])
        if len(argv) < 2 or f"{argv[0]} {argv[1]}" not in _TABLE:
            return None, [], f"usage: needsbot {argv[0]} {{{','.join(tasks)}}} [options]"
        name = f"{argv[0]} {argv[1]}"
        return _TABLE[name], argv[2:], name
    if argv[0] in _TABLE:
        return _TABLE[argv[0]], argv[1:], argv[0]
    return None, [], f"needsbot: unknown command {argv[0]!r}\n\n{usage()}"


def main(argv: Optional[List[str]] = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(usage())
        return 0
    if argv[0] == "--version":
        from needsbot import __version__
        print(f"needsbot {__version__}")
        return 0
    module, rest, name = resolve(argv)
    if module is None:
        print(name, file=sys.stderr)
        return 2
    try:
        return int(importlib.import_module(module).main(rest) or 0)
    except KeyboardInterrupt:
        # Ctrl-C before a command took it over (while Python imports it) or in
        # a command with nothing to save: one line, no traceback.  The long
        # commands save their finished work themselves (train: --resume;
        # compare, sweep: the same command again).
        print(f"needsbot {name}: interrupted (Ctrl-C); finished work is kept; run the "
              f"same command again to continue", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
