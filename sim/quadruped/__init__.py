"""The PyBullet model of the needsbot quadruped (shared/robot.ini).

Importing this package registers the Gymnasium environment
``needsbot/Quadruped-v0`` (:class:`needsbot.sim.quadruped.env.QuadrupedEnv`)::

    import gymnasium as gym
    import needsbot.sim.quadruped
    env = gym.make("needsbot/Quadruped-v0")
"""
import gymnasium

ENV_ID = "needsbot/Quadruped-v0"

if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="needsbot.sim.quadruped.env:QuadrupedEnv")

#: QuadrupedBody's (and QuadrupedEnv's) options of the heading's work
#: (README.md, "Heading"; body.py says what each does), each a bool, off by
#: default: the committed results were made without them.  The trainer's
#: --stand-anchors, --gyro-mean-rate, --imu-noise-floor, kept in a run's
#: settings.json and as 0 / 1 in its policy.ini [trainer] section.
SIM_OPTIONS = ("stand_anchors", "gyro_mean_rate", "imu_noise_floor")
