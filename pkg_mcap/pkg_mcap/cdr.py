"""Fast CDR (little-endian, XCDR1) decoding of the graph's own types, without rclpy.

JointState: Header (Time stamp; string frame_id), string[] name, float64[] position,
velocity, effort. Alignment is relative to the byte after the 4-byte encapsulation header.
"""

from __future__ import annotations

import struct

from pkg_common.wire import header_stamp_ns

_U32 = struct.Struct("<I")
_TIME = struct.Struct("<iI")


class CdrError(ValueError):
    pass


def _check_header(data: bytes) -> None:
    if len(data) < 4 or data[1] != 0x01:  # CDR_LE (00 01) is what rmw_fastrtps writes
        raise CdrError("not little-endian CDR")


def stamp_ns(data: bytes) -> int:
    """The header stamp [ns] of a message whose first field is std_msgs/Header (or Time);
    CdrError when ``data`` is not little-endian CDR or too short."""
    _check_header(data)
    try:
        return header_stamp_ns(data)
    except struct.error as err:
        raise CdrError(f"too short for a stamp: {err}") from None


def decode_joint_state(data: bytes):
    """(stamp_ns, names, position, velocity, effort) of a sensor_msgs/JointState; the three
    arrays as tuples of floats."""
    _check_header(data)
    try:
        sec, nanosec = _TIME.unpack_from(data, 4)
        offset = 12
        (length,) = _U32.unpack_from(data, offset)
        offset += 4 + length
        offset += -(offset - 4) % 4
        (count,) = _U32.unpack_from(data, offset)
        offset += 4
        names = []
        for _ in range(count):
            offset += -(offset - 4) % 4
            (length,) = _U32.unpack_from(data, offset)
            names.append(data[offset + 4: offset + 3 + length].decode())
            offset += 4 + length
        arrays = []
        for _ in range(3):
            offset += -(offset - 4) % 4
            (count,) = _U32.unpack_from(data, offset)
            offset += 4
            if count:
                offset += -(offset - 4) % 8
            arrays.append(struct.unpack_from(f"<{count}d", data, offset))
            offset += 8 * count
    except (struct.error, ValueError) as err:
        raise CdrError(f"truncated JointState: {err}") from None
    return sec * 1_000_000_000 + nanosec, names, *arrays
