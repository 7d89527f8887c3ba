"""Robot modes and the controller alarm ids mgtui names (Dobot alarm_controller.json, G4 §2.3)."""

from __future__ import annotations

import re

MODE_ENABLED = 5
MODE_RUNNING = 7
MODE_ERROR = 9
MODE_DISABLED = 4
MODE_POWERED_OFF = 3
MODE_JOG = 11

ROBOT_MODES = {
    1: "initialising", 2: "brake released", 3: "powered off", 4: "disabled", 5: "enabled",
    6: "drag mode", 7: "running", 8: "recording", 9: "alarm", 10: "paused", 11: "jogging",
}

ALARMS = {
    -2: "collision detected",
    1: "UniIO board dropped", 2: "axis 1 dropped", 3: "axis 2 dropped", 4: "axis 3 dropped", 5: "axis 4 dropped",
    16: "inverse kinematics error with singularity", 17: "inverse kinematics error, no solution",
    18: "target triggers a joint limit", 22: "wrong arm orientation switch",
    23: "linear-motion plan point out of the working area", 24: "arc plan point out of the working area",
    26: "bad speed parameters", 30: "inching target inaccessible", 32: "singularity while moving",
    33: "no inverse kinematics solution while moving", 34: "inverse kinematics result out of the working area",
    48: "J1 overspeed", 49: "J2 overspeed", 50: "J3 overspeed", 51: "J4 overspeed",
    52: "J1 position out of range", 53: "J2 position lag error", 54: "J3 position lag error",
    55: "J4 position lag error",
    64: "J1 exceeds its positive limit", 65: "J1 exceeds its negative limit",
    66: "J2 exceeds its positive limit", 67: "J2 exceeds its negative limit",
    68: "J3 exceeds its positive limit", 69: "J3 exceeds its negative limit",
    70: "J4 exceeds its positive limit", 71: "J4 exceeds its negative limit",
    72: "parallelogram positive limit (J3 − J2 too large)", 73: "parallelogram negative limit (J3 − J2 too small)",
    80: "J1 lost steps", 81: "J2 lost steps", 82: "J3 lost steps", 83: "J4 lost steps",
    84: "algorithm timeout", 85: "hardware or software emergency stop", 86: "user emergency stop",
    104: "homing failed", 105: "servo-on failed", 110: "encoder position error", 112: "collision detected",
    12288: "emergency stop detected", 12289: "external emergency stop", 12292: "safeguard stop",
    12293: "servo offline", 12294: "collision detected",
}

NEEDS_CAUSE_FIXED = {85, 86, 12288, 12289, 12292}
"""Alarms that clearing alone does not end: release the stop first."""


def alarm_meaning(alarm_id: int) -> str:
    return ALARMS.get(alarm_id, "see the alarm list in DobotStudio Pro")


def parse_error_ids(values: str) -> list[int]:
    """`GetErrorID()`'s value block `[[ctrl...],[servo1],...]` → every id, controller ids first."""
    ids = re.findall(r"-?\d+", values)
    if any(len(v.lstrip("-")) > 9 for v in ids):
        raise ValueError(f"not alarm ids: {values[:80]!r}")
    return [int(v) for v in ids]
