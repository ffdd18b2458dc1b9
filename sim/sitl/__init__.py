"""SITL: the firmware binary against a simulated body (bridge.py)."""
