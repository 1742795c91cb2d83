"""Any message type as a table: decoded from the schema the bag carries (mcap-ros2-support's
decoder), never from installed Python classes, and flattened by field path. No rclpy.

Columns, per topic:
- the time first: ``t_header_stamp`` (s, exact to the ns) where the type has a
  ``header.stamp``, otherwise ``t_log_time``; the column's name says which;
- every field by its path: ``header.frame_id``, ``nested.field``;
- an array whose length is the same in every message of the topic and at most
  ``EXPAND_MAX`` (fixed-size arrays, and small ones like a JointState's position) is one
  column per element, ``position.0``; any other array is one column holding a JSON list.
Floats are written with ``repr`` (CSV) or as float64 (Parquet), so that they read back exactly.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

from mcap_ros2.decoder import DecoderFactory
from pkg_common.safe_files import open_write

EXPAND_MAX = 32  # [elements] longer (or varying) arrays are one JSON column


def _linear_name_checks() -> None:
    """mcap-ros2-support's parser (rosidl_adapter, vendored) checks a message's field and
    constant names for duplicates with ``list.count`` per name: quadratic in the fields. A
    schema of 10,000 float64 fields took 2.71 s to parse, 2.46 s of it in ``count``, and 40,000
    fields over a minute. The same check, by a Counter: linear. Applied once, at import."""
    from collections import Counter

    from mcap_ros2._vendor.rosidl_adapter import parser

    spec = parser.MessageSpecification
    if getattr(spec, "_lab_linear", False):
        return

    def __init__(self, pkg_name, msg_name, fields, constants):
        self.base_type = parser.BaseType(
            pkg_name + parser.PACKAGE_NAME_MESSAGE_TYPE_SEPARATOR + msg_name)
        self.msg_name, self.annotations = msg_name, {}
        for kind, items, cls in (("fields", fields, parser.Field),
                                 ("constants", constants, parser.Constant)):
            items = list(items)
            for index, item in enumerate(items):
                if not isinstance(item, cls):
                    raise TypeError(f"{kind[:-1]} {index} must be a '{cls.__name__}' "
                                    "instance")
            twice = sorted(n for n, k in Counter(i.name for i in items).items() if k > 1)
            if twice:
                raise ValueError(f"the {kind} iterable contains duplicate names: "
                                 + ", ".join(twice))
            setattr(self, kind, items)

    spec.__init__ = __init__
    spec._lab_linear = True


_linear_name_checks()


class _Array(list):
    """An array field's values, marked as such while flattening."""


def _flatten(value, path: str, out: dict) -> None:
    slots = getattr(value, "__slots__", None)
    if slots is not None:
        for name in slots:
            _flatten(getattr(value, name), f"{path}.{name}" if path else name, out)
    elif isinstance(value, (list, tuple, bytes, bytearray)):
        out[path] = _Array(value)
    else:
        out[path] = value


def _plain(value):
    """A decoded value as JSON-able data (messages as dicts)."""
    slots = getattr(value, "__slots__", None)
    if slots is not None:
        return {name: _plain(getattr(value, name)) for name in slots}
    if isinstance(value, (list, tuple, bytes, bytearray)):
        return [_plain(v) for v in value]
    return value


def decoded_rows(bag, topic: str, keep=None):
    """(time column name, [(time ns, {path: value})]) of every message of ``topic`` (only
    those whose (channel, log time, sequence) is in ``keep``, when given)."""
    factory, rows = DecoderFactory(), []
    for contents in bag.files:  # channel ids are per file
        decoders = {}
        for cid, channel in contents.channels.items():
            if channel.topic == topic:
                decoders[cid] = factory.decoder_for(channel.message_encoding,
                                                    contents.schemas.get(channel.schema_id))
        for message in contents.messages:
            decoder = decoders.get(message[0])
            if decoder is not None and (keep is None or
                                        (message[0], message[1], message[4]) in keep):
                flat: dict = {}
                _flatten(decoder(message[2]), "", flat)
                rows.append((message[1], flat))
    stamped = bool(rows) and all("header.stamp.sec" in flat for _, flat in rows)
    if stamped:
        rows = [(flat["header.stamp.sec"] * 1_000_000_000 + flat["header.stamp.nanosec"], flat)
                for _, flat in rows]
    return ("t_header_stamp" if stamped else "t_log_time"), rows


def table(bag, topic: str, keep=None) -> tuple[list[str], list[list]]:
    """(column names, rows of values) of ``topic`` by the rules above."""
    time_name, rows = decoded_rows(bag, topic, keep)
    lengths: dict = {}
    for _, flat in rows:
        for path, value in flat.items():
            if isinstance(value, _Array):
                lengths.setdefault(path, set()).add(len(value))
    expand = {p for p, n in lengths.items() if len(n) == 1 and next(iter(n)) <= EXPAND_MAX}
    columns: dict = {}
    flat_rows = []
    for t, flat in rows:
        out = {}
        for path, value in flat.items():
            if not isinstance(value, _Array):
                out[path] = value
            elif path in expand:
                for i, item in enumerate(value):
                    sub: dict = {}
                    _flatten(item, f"{path}.{i}", sub)
                    for k, v in sub.items():
                        out[k] = json.dumps(_plain(list(v))) if isinstance(v, _Array) else v
            else:
                out[path] = json.dumps(_plain(list(value)))
        for name in out:
            columns.setdefault(name, None)
        flat_rows.append((t, out))
    names = list(columns)
    return [time_name, *names], [[t, *(out.get(n) for n in names)] for t, out in flat_rows]


def _text(value) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    return str(value)


def seconds(ns: int) -> str:
    sign, ns = ("-", -ns) if ns < 0 else ("", ns)
    return f"{sign}{ns // 1_000_000_000}.{ns % 1_000_000_000:09d}"


def write_csv(path: Path, header: list, rows: list) -> None:
    with open_write(path.parent, path, newline="") as handle:
        out = csv.writer(handle)
        out.writerow(header)
        out.writerows([seconds(row[0]), *map(_text, row[1:])] for row in rows)


def field_types(schema) -> dict:
    """Each primitive field's ROS type by its path (array elements and nested messages by the
    field names alone: ``basic_types_values.int8_value``), from the bag's own definition;
    {} when it cannot be parsed (the columns' types then come from their values)."""
    from mcap_ros2._dynamic import _for_each_msgdef

    if schema is None or schema.encoding != "ros2msg":
        return {}
    specs = {}

    def keep(name, short, spec):
        specs[short] = spec
        specs.setdefault(name, spec)

    try:
        _for_each_msgdef(schema.name, schema.data.decode(), keep)
    except Exception:  # noqa: BLE001 - a definition is data: no types, never a failure
        return {}
    out: dict = {}

    def walk(spec, prefix, depth):
        for f in spec.fields:
            path = f"{prefix}{f.name}"
            if f.type.is_primitive_type():
                out[path] = f.type.type
            elif depth < 32:
                inner = specs.get(f"{f.type.pkg_name}/{f.type.type}")
                if f.type.pkg_name == "builtin_interfaces" and f.type.type in ("Time",
                                                                              "Duration"):
                    out[f"{path}.sec"], out[f"{path}.nanosec"] = "int32", "uint32"
                elif inner is not None:
                    walk(inner, f"{path}.", depth + 1)

    first = specs.get(schema.name) or specs.get("/".join(schema.name.split("/")[::2]))
    if first is not None:
        walk(first, "", 0)
    return out


_ARROW = {"bool": "bool_", "byte": "uint8", "char": "uint8", "int8": "int8", "uint8": "uint8",
          "int16": "int16", "uint16": "uint16", "int32": "int32", "uint32": "uint32",
          "int64": "int64", "uint64": "uint64", "float32": "float32", "float64": "float64",
          "string": "string", "wstring": "string"}


def _element_path(column: str) -> str:
    """``a.0.b.2`` -> ``a.b``: the field path of an expanded array's column."""
    return ".".join(part for part in column.split(".") if not part.isdigit())


def _inferred(values: list):
    """An Arrow type for a column of values whose field type is unknown: every integer held
    (int64, or uint64 for values of 2^63 and over), floats as float64."""
    import pyarrow as pa

    kinds = {type(v) for v in values if v is not None}
    if kinds == {bool}:
        return pa.bool_()
    if kinds == {int}:
        return pa.uint64() if max(filter(None.__ne__, values), default=0) >= 2 ** 63 and \
            min(filter(None.__ne__, values), default=0) >= 0 else pa.int64()
    if kinds and kinds <= {int, float}:
        return pa.float64()
    return pa.string()


def write_parquet(path: Path, header: list, rows: list, types: dict | None = None) -> None:
    """One Parquet table: the time as int64 nanoseconds (``<name>_ns``), each column of the
    Arrow type of its ROS field (``types``: :func:`field_types`; int8 to uint64, float32,
    float64, bool, string; byte and char as uint8), else of its values; a variable or long
    array is a JSON string column."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    types = types or {}
    data = {f"{header[0]}_ns": pa.array([row[0] for row in rows], type=pa.int64())}
    for k, name in enumerate(header[1:], start=1):
        values = [row[k] for row in rows]
        ros = types.get(_element_path(name))
        if any(isinstance(v, str) for v in values) and ros not in ("string", "wstring"):
            arrow = pa.string()  # a JSON list
        elif ros in _ARROW:
            arrow = getattr(pa, _ARROW[ros])()
        else:
            arrow = _inferred(values)
        if pa.types.is_string(arrow):
            values = [None if v is None else str(v) for v in values]
        elif pa.types.is_floating(arrow):
            values = [None if v is None else float(v) for v in values]
        elif pa.types.is_integer(arrow):
            values = [None if v is None else int(v) for v in values]
        data[name] = pa.array(values, arrow)
    with open_write(path.parent, path, binary=True) as handle:
        pq.write_table(pa.table(data), handle)
