"""``python -m tools``: list the bring-up tools (each is ``python -m tools.NAME``)."""
import sys

TOOLS = [
    ("i2cscan", "list the devices on an I2C bus and name the known ones"),
    ("imu", "find the MPU-6050/6500/9250, settings file, --calibrate, live roll/pitch/yaw"),
    ("servo_cal", "interactive servo calibration (centre, direction, limits) -> servo_calibration.ini"),
    ("policy", "inspect a policy file, or diff two"),
    ("plot", "training curves of a run folder, or attitude and timing of a firmware log"),
    ("gen_vectors", "rewrite the driver test vectors in tests/vectors"),
]


def main() -> int:
    print("needsbot bring-up tools: python -m tools.NAME --help\n")
    for name, what in TOOLS:
        print(f"  {name:12s} {what}")
    print("\nEvery hardware tool takes --bus N (default 1) and --emulate (no hardware needed).")
    return 0


if __name__ == "__main__":
    sys.exit(main())
