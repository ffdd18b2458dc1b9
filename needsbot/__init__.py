"""needsbot: a servo quadruped that learns to walk with needs learning.

One import namespace, mapped onto the project's folders (pyproject.toml):

========================  ===============  ==========================================
package                   folder           job
========================  ===============  ==========================================
``needsbot.core``         needsbot/core/   the cffi binding of shared/ (the C core the
                                           firmware links) and its thin Python layer
``needsbot.chips``        needsbot/chips/  the robot's chips as register models, once
                                           (the tools' emulated bus, the SITL bridge)
``needsbot.sim``          sim/             cart-pole, the PyBullet quadruped, SITL
``needsbot.trainer``      trainer/         experiments: train, evaluate, compare, sweep
``needsbot.tools``        tools/           bring-up on the robot (smbus2)
``needsbot.shared``       shared/          the INI data files beside the C
========================  ===============  ==========================================

Imports run one way: core <- chips <- sim <- trainer, and chips <- tools.  The
``needsbot`` command (needsbot.cli) reaches every user-facing command.
"""
from importlib import resources
from pathlib import Path

__version__ = "0.2.0"


def data_file(name: str) -> Path:
    """Path of a data file shipped with the package (robot.ini,
    servo_calibration.ini, imu.ini): the installed copy, or shared/ in a
    checkout.  FileNotFoundError naming the file if it is not there."""
    path = Path(str(resources.files("needsbot.shared").joinpath(name)))
    if not path.is_file():
        raise FileNotFoundError(f"{path}: needsbot's data file {name!r} is missing; fix: "
                                f"reinstall needsbot (pip install --force-reinstall needsbot)")
    return path
