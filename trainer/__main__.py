"""``python -m trainer COMMAND ...``: the experiment commands.

Each command is a module with ``main(argv) -> int``; this file only
dispatches, so ``python -m trainer COMMAND --help`` shows the command's own
typed arguments.
"""
import importlib
import sys

# command -> module; "compare" and "sweep" take the task as their first argument.
COMMANDS = {
    "cartpole": "trainer.cartpole",
    "quadruped": "trainer.quadruped",
    "evaluate": "trainer.evaluate",
}
COMPARE = {
    "cartpole": "trainer.compare_cartpole",
    "quadruped": "trainer.compare_quadruped",
}
SWEEP = {
    "cartpole": "trainer.sweep_cartpole",
}
# Commands whose first argument names the task.
BY_TASK = {"compare": COMPARE, "sweep": SWEEP}

USAGE = """usage: python -m trainer COMMAND [options]

commands:
  cartpole            train one learner on the paper's cart-pole task
  quadruped           train one learner on the PyBullet quadruped
  compare cartpole    needs learning vs Q-learning over many seeds, with plots
  compare quadruped   the same on the quadruped
  evaluate POLICY     run a quadruped policy greedily and measure its gait
  sweep cartpole      run a sweep spec (TOML) of cart-pole configurations

python -m trainer COMMAND --help shows a command's options."""


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(USAGE)
        return 0
    cmd, rest = argv[0], argv[1:]
    if cmd in BY_TASK:
        tasks = BY_TASK[cmd]
        if not rest or rest[0] not in tasks:
            print("usage: python -m trainer %s {%s} [options]" % (cmd, ",".join(tasks)),
                  file=sys.stderr)
            return 2
        module, rest = tasks[rest[0]], rest[1:]
    elif cmd in COMMANDS:
        module = COMMANDS[cmd]
    else:
        print(f"unknown command {cmd!r}\n\n{USAGE}", file=sys.stderr)
        return 2
    return int(importlib.import_module(module).main(rest) or 0)


if __name__ == "__main__":
    sys.exit(main())
