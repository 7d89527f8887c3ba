"""The 1440-byte real-time packet the MG400 pushes on port 30004 every 8 ms (little-endian).

Only the fields mgtui reads are named; the rest stays padding at its documented offset
(mg400-interfaces.md §2).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

PACKET_BYTES = 1440
TEST_VALUE = 0x0123456789ABCDEF

PACKET = np.dtype({
    "names": ["length", "robot_mode", "timestamp_ms", "test_value", "speed_scaling", "q_target_deg",
              "q_actual_deg", "tool_vector_actual", "user", "tool", "enable_status", "running_status",
              "error_status"],
    "formats": ["<u2", "<u8", "<u8", "<u8", "<f8", ("<f8", 6), ("<f8", 6), ("<f8", 6), "u1", "u1", "u1", "u1",
                "u1"],
    "offsets": [0, 24, 32, 48, 64, 192, 432, 624, 1012, 1013, 1026, 1028, 1029],
    "itemsize": PACKET_BYTES,
})


class Feedback(NamedTuple):
    robot_mode: int
    timestamp_ms: int
    joints_deg: tuple[float, float, float, float]
    pose: tuple[float, float, float, float]
    """x, y, z (mm), r (deg) of the active tool, as the controller computes it."""
    error: bool
    enabled: bool


def decode(packet: bytes) -> Feedback:
    """Raise ValueError on a wrong length or test value (the stream lost sync)."""
    if len(packet) != PACKET_BYTES:
        raise ValueError(f"feedback packet of {len(packet)} bytes, expected {PACKET_BYTES}")
    rec = np.frombuffer(packet, dtype=PACKET, count=1)[0]
    if int(rec["test_value"]) != TEST_VALUE or int(rec["length"]) != PACKET_BYTES:
        raise ValueError("feedback packet out of sync (test value or length wrong)")
    return Feedback(int(rec["robot_mode"]), int(rec["timestamp_ms"]),
                    tuple(float(v) for v in rec["q_actual_deg"][:4]),
                    tuple(float(v) for v in rec["tool_vector_actual"][:4]),
                    bool(rec["error_status"]), bool(rec["enable_status"]))


def encode(fb: Feedback) -> bytes:
    """The packet a controller would send (the fake MG400 uses it)."""
    rec = np.zeros(1, dtype=PACKET)
    rec["length"] = PACKET_BYTES
    rec["test_value"] = TEST_VALUE
    rec["robot_mode"] = fb.robot_mode
    rec["timestamp_ms"] = fb.timestamp_ms
    rec["speed_scaling"] = 1.0
    rec["q_target_deg"][0, :4] = fb.joints_deg
    rec["q_actual_deg"][0, :4] = fb.joints_deg
    rec["tool_vector_actual"][0, :4] = fb.pose
    rec["error_status"] = int(fb.error)
    rec["enable_status"] = int(fb.enabled)
    return rec.tobytes()


_START = PACKET_BYTES.to_bytes(2, "little")
_TEST = TEST_VALUE.to_bytes(8, "little")


def resync_offset(buf: bytes) -> int:
    """Where the next plausible packet starts in `buf` after byte 0 (its length field and test
    value in place), or how much can be dropped when none is in sight yet."""
    i = buf.find(_START, 1)
    while i != -1:
        if len(buf) < i + 56 or buf[i + 48:i + 56] == _TEST:
            return i
        i = buf.find(_START, i + 1)
    return max(1, len(buf) - 55)
