"""The live parameter changes a bag recorded: ``/controller/live_changes`` (rcl_interfaces/
ParameterEvent, stamped with the state each change took effect at), decoded from the schema
the bag carries (mcap-ros2-support's decoder). No rclpy: the analysis and ``--from-bag`` read
them alike."""

from __future__ import annotations

from mcap_ros2.decoder import DecoderFactory
from pkg_common.names import LIVE_CHANGES

from .bag_files import BagError, read_files

# rcl_interfaces/msg/ParameterType -> the ParameterValue field holding that type's value
_FIELDS = {1: "bool_value", 2: "integer_value", 3: "double_value", 4: "string_value",
           5: "byte_array_value", 6: "bool_array_value", 7: "integer_array_value",
           8: "double_array_value", 9: "string_array_value"}


def _value(value):
    field = _FIELDS.get(value.type)
    if field is None:
        raise BagError(f"a {LIVE_CHANGES} value of parameter type {value.type}, which has none")
    got = getattr(value, field)
    return list(got) if field.endswith("_array_value") else got


def read_live_changes(path, contents=None) -> list[tuple[int, dict]]:
    """[(stamp_ns, {name: value})] in the bag's order; [] when it recorded none. Raises
    BagError for a message that cannot be read (a bag's bytes are data)."""
    contents = contents or read_files(path)
    factory, changes = DecoderFactory(), []
    for file in contents.files:
        decoders = {cid: factory.decoder_for(c.message_encoding, file.schemas.get(c.schema_id))
                    for cid, c in file.channels.items() if c.topic == LIVE_CHANGES}
        for message in file.messages:
            decode = decoders.get(message[0])
            if decode is None:
                continue
            try:
                event = decode(message[2])
                values = {p.name: _value(p.value) for p in event.changed_parameters}
                stamp = event.stamp.sec * 1_000_000_000 + event.stamp.nanosec
            except BagError:
                raise
            except Exception as err:  # noqa: BLE001 - a bag's bytes are data: one line
                raise BagError(f"{path}: a {LIVE_CHANGES} message cannot be decoded "
                               f"({type(err).__name__}: {err})") from None
            if values:
                changes.append((stamp, values))
    return changes
