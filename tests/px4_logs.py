"""The PX4 sample logs of tests/data/px4 (BSD-3-Clause, from pyulog's test data) and a ULog editor for bad inputs."""

from __future__ import annotations

import struct
from pathlib import Path

DATA = Path(__file__).resolve().parent / "data" / "px4"
HOP = DATA / "sample_px4_events.ulg"
"""31 s PX4 SITL flight: take-off to about 2 m and landing (no simulator truth)."""
AT_REST = DATA / "sample_logging_tagged_and_default_params.ulg"
"""10.8 s PX4 SITL on the ground, with simulator truth."""


def without_topics(src: Path, dst: Path, names) -> Path:
    """Copy the ULog ``src`` to ``dst`` without the subscriptions ('A') and data ('D') of the topics ``names``:
    a well-formed ULog that simply never logged them."""
    data = src.read_bytes()
    out = bytearray(data[:16])
    pos, dropped = 16, set()
    while pos + 3 <= len(data):
        size, kind = struct.unpack_from("<HB", data, pos)
        body = data[pos + 3: pos + 3 + size]
        keep = True
        if kind == ord("A"):
            msg_id = struct.unpack_from("<H", body, 1)[0]
            if body[3:].decode("ascii", "replace") in names:
                dropped.add(msg_id)
                keep = False
        elif kind == ord("D") and struct.unpack_from("<H", body, 0)[0] in dropped:
            keep = False
        if keep:
            out += data[pos: pos + 3 + size]
        pos += 3 + size
    dst.write_bytes(bytes(out))
    return dst
