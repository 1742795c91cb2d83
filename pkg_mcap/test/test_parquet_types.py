"""Parquet export of every type: rosbag2's own test bag cdr_test (test_msgs/Arrays and
BasicTypes: every integer width signed and unsigned, byte, char, float32/64, strings, fixed
arrays, nested messages and arrays of them) in Parquet, cell for cell against the CSV export and
against what rosbags (an independent reader) decodes; each column of its field's type."""

import csv
import dataclasses
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from rosbags.highlevel import AnyReader

# rosbag2's own test bag, copied from ../shared/realbags so that any clone has it
CDR_TEST = Path(__file__).resolve().parents[2] / "tests" / "realbags" / "cdr_test"
WIDTHS = {"int8": "int8", "uint8": "uint8", "int16": "int16", "uint16": "uint16",
          "int32": "int32", "uint32": "uint32", "int64": "int64", "uint64": "uint64",
          "float32": "float", "float64": "double", "bool": "bool", "byte": "uint8",
          "char": "uint8", "string": "string"}


# rosbags gives a message's constants as fields (ROS names them in upper case; they are not
# in the bytes), and the placeholder byte CDR holds for a message without fields
NOT_DATA = "structure_needs_at_least_one_member"


def octet(column: str, value):
    """rosbags reads ROS 2's ``byte`` as int8 (-1); ROS 2's byte is an unsigned octet, as the
    bag's own definition says (``byte[3] byte_values_default [0, 1, 255]``): compared so.
    cdr_test's byte fields are its ``byte_value*`` ones."""
    return value % 256 if ".byte_value" in f".{column}" and isinstance(value, int) else value


def flatten(value, path, out):
    """rosbags' message as columns: the lab's rule (an array of at most 32 elements, the same
    length in every message, is one column per element)."""
    if dataclasses.is_dataclass(value):
        for f in dataclasses.fields(value):
            if f.name == "__msgtype__" or f.name.isupper() or f.name == NOT_DATA:
                continue
            flatten(getattr(value, f.name), f"{path}.{f.name}" if path else f.name, out)
    elif isinstance(value, (list, tuple, np.ndarray)):
        for i, item in enumerate(value):
            flatten(item, f"{path}.{i}", out)
    else:
        out[path] = value.item() if isinstance(value, np.generic) else value


def rosbags_rows(topic):
    with AnyReader([CDR_TEST]) as reader:
        connections = [c for c in reader.connections if c.topic == topic]
        rows = []
        for connection, _, raw in reader.messages(connections=connections):
            flat = {}
            flatten(reader.deserialize(raw, connection.msgtype), "", flat)
            rows.append(flat)
    return rows


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    if not CDR_TEST.is_dir():
        pytest.fail(f"{CDR_TEST} is missing (rosbag2's test bag, tests/realbags)")
    out = {}
    for fmt in ("csv", "parquet"):
        folder = tmp_path_factory.mktemp(fmt)
        done = subprocess.run([sys.executable, "-m", "pkg_mcap.bag_tools", "export",
                               str(CDR_TEST), "--csv", str(folder), "--format", fmt],
                              capture_output=True, text=True, timeout=120)
        assert done.returncode == 0 and "Traceback" not in done.stderr, done.stderr
        out[fmt] = folder
    return out


@pytest.mark.parametrize("topic", ["/array_topic", "/test_topic"])
def test_every_parquet_cell_equals_rosbags_and_the_csv(exported, topic):
    name = topic.strip("/")
    table = pq.read_table(exported["parquet"] / f"{name}.parquet")
    with open(exported["csv"] / f"{name}.csv") as handle:
        csv_rows = list(csv.DictReader(handle))
    theirs = rosbags_rows(topic)
    columns = [c for c in table.column_names if not c.endswith("_ns")]
    assert len(theirs) == table.num_rows == len(csv_rows) >= 3
    assert set(columns) == set(theirs[0]), set(columns) ^ set(theirs[0])
    cells = 0
    for column in columns:
        values = table.column(column).to_pylist()
        for row, (value, their, text) in enumerate(zip(values, (r[column] for r in theirs),
                                                       (r[column] for r in csv_rows))):
            their = octet(column, their)
            assert value == their, (column, row, value, their)
            assert text == (repr(their) if isinstance(their, float) else str(their)), \
                (column, row, text, their)
            cells += 1
    assert cells >= 3 * len(columns)


def test_each_column_has_its_fields_type(exported):
    schema = pq.read_table(exported["parquet"] / "test_topic.parquet").schema
    for field, arrow in WIDTHS.items():
        if field != "string":
            assert str(schema.field(f"{field}_value").type) == arrow, field
    arrays = pq.read_table(exported["parquet"] / "array_topic.parquet").schema
    assert str(arrays.field("int64_values_default.2").type) == "int64"
    assert str(arrays.field("uint64_values_default.2").type) == "uint64"
    assert str(arrays.field("basic_types_values.1.int8_value").type) == "int8"
    assert str(arrays.field("string_values_default.1").type) == "string"
