"""Nothing damaged passes as complete, and a bag is every file rosbag2 says it is.

The reference for every message is mcap's own reader on the undamaged file (not ours); split
bags are written with mcap's own Writer, and the two bags rosbag2 wrote (../shared/realbags)
are read against their own metadata.yaml (tests/realbags)."""

import random
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader
from mcap.writer import Writer
from pkg_common.messages import joint_state
from pkg_common.names import JOINT_NAMES
from pkg_mcap.bag_files import read_files
from pkg_mcap.bag_writer import BagWriter, metadata_document
from pkg_mcap.reader import BagError, read_bag, read_raw
from rclpy.serialization import serialize_message

# rosbag2's own test bags (Apache-2.0; tests/realbags/README.md), copied from
# ../shared/realbags so that any clone has them
REALBAGS = Path(__file__).resolve().parents[2] / "tests" / "realbags"


def bag_tools(*args):
    return subprocess.run([sys.executable, "-m", "pkg_mcap.bag_tools", *map(str, args)],
                          capture_output=True, text=True, timeout=60)


@pytest.fixture(scope="module")
def recorded(tmp_path_factory) -> Path:
    """A 2 s bag of two topics in many small chunks (the recorder's writer)."""
    folder = tmp_path_factory.mktemp("bags") / "run"
    writer = BagWriter(folder, chunk_size=16 * 1024)
    writer.add_topic("/joint_states", "sensor_msgs/msg/JointState")
    writer.add_topic("/joint_commands", "sensor_msgs/msg/JointState")
    for n in range(2000):
        t = n * 1_000_000
        writer.write("/joint_states", serialize_message(joint_state(
            t, JOINT_NAMES, (0.1 * n, 0.2, 0.3), (1.0, 2.0, 3.0), (n, n, n))), t, t)
        writer.write("/joint_commands", serialize_message(joint_state(
            t, JOINT_NAMES, (), (), (n, -n, 0.5))), t, t)
    writer.close()
    return folder


def reference(path: Path) -> dict:
    """(topic, log time) -> bytes of every message, by mcap's own reader."""
    with open(path, "rb") as stream:
        return {(channel.topic, message.log_time): message.data
                for _, channel, message in make_reader(stream).iter_messages()}


def copy_with(folder: Path, target: Path, change) -> Path:
    target.mkdir()
    (target / "metadata.yaml").write_text((folder / "metadata.yaml").read_text()
                                          .replace("run_0.mcap", "copy_0.mcap"))
    data = bytearray((folder / "run_0.mcap").read_bytes())
    (target / "copy_0.mcap").write_bytes(bytes(change(data)))
    return target


def chunk_offsets(path: Path) -> list[int]:
    data, pos, out = path.read_bytes(), 8, []
    while pos + 9 <= len(data):
        opcode, length = data[pos], int.from_bytes(data[pos + 1:pos + 9], "little")
        if opcode == 0x06:
            out.append(pos)
        pos += 9 + length
    return out


def same_messages(bag_path: Path, ref: dict) -> int:
    """Every message the reader gives is byte-identical to the undamaged bag's; returns
    how many it gave."""
    raw, _ = read_raw(bag_path)
    for message in raw:
        assert ref[(message.topic, message.log_time)] == message.data
    return len(raw)


def test_the_undamaged_bag_is_complete_and_equals_mcaps_reading(recorded):
    ref = reference(recorded / "run_0.mcap")
    bag = read_files(recorded)
    assert bag.state() == "complete" and not bag.warnings and len(bag.files[0].damage) == 0
    assert same_messages(recorded, ref) == len(ref) == 4000
    assert len(chunk_offsets(recorded / "run_0.mcap")) > 10


def test_flipped_bytes_in_three_chunks_are_named_and_the_rest_is_exact(recorded, tmp_path):
    ref = reference(recorded / "run_0.mcap")
    chunks = chunk_offsets(recorded / "run_0.mcap")
    targets = [chunks[1], chunks[len(chunks) // 2], chunks[-2]]

    def flip(data):
        for offset in targets:
            data[offset + 200] ^= 0x40  # inside the compressed records
        return data

    copy = copy_with(recorded, tmp_path / "copy", flip)
    bag = read_files(copy)
    assert bag.state() == "DAMAGED"
    assert [d.offset for d in bag.damage] == targets
    lost = sum(d.messages for d in bag.damage)
    assert same_messages(copy, ref) == 4000 - lost and lost > 0
    out = bag_tools("info", copy)
    assert out.returncode == 1 and "State:             DAMAGED: 3 damaged part(s)" in out.stdout
    assert f"at byte {targets[1]}" in out.stdout and "complete" not in out.stdout.split(
        "State:")[1].splitlines()[0]
    refused = bag_tools("export", copy, "--csv", tmp_path / "csv")
    assert refused.returncode == 2 and "DAMAGED" in refused.stderr
    assert len(refused.stderr.strip().splitlines()) == 1
    kept = bag_tools("export", copy, "--csv", tmp_path / "csv", "--skip-damaged")
    assert kept.returncode == 0 and kept.stderr.count("left out:") == 3
    rows = (tmp_path / "csv" / "joint_states.csv").read_text().splitlines()
    readable = [m for m in read_raw(copy)[0] if m.topic == "/joint_states"]
    assert len(rows) - 1 == len(readable) < 2000
    # reindex keeps every readable chunk, those after a damaged one too
    assert bag_tools("reindex", copy).returncode == 0
    again = read_files(copy)
    assert again.state() == "complete" and same_messages(copy, ref) == 4000 - lost
    assert (copy / "copy_0.mcap.damaged").is_file()
    meta = yaml.safe_load((copy / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["message_count"] == 4000 - lost


@pytest.mark.parametrize("where", ["footer", "summary", "statistics", "data_end", "index"])
def test_damage_outside_the_chunks_is_found_too(recorded, tmp_path, where):
    data = (recorded / "run_0.mcap").read_bytes()
    footer = len(data) - 8 - 29
    summary = int.from_bytes(data[footer + 9:footer + 17], "little")
    offsets = {"footer": footer + 9 + 5, "summary": summary + 30,
               "statistics": data.index(b"\x0b", summary) + 12,
               "data_end": summary - 3,
               "index": chunk_offsets(recorded / "run_0.mcap")[3] - 5}

    def flip(buf):
        buf[offsets[where]] ^= 0x01
        return buf

    copy = copy_with(recorded, tmp_path / "copy", flip)
    bag = read_files(copy)
    assert bag.state() != "complete", where
    same_messages(copy, reference(recorded / "run_0.mcap"))


def test_no_random_single_bit_flip_passes_as_complete(recorded, tmp_path):
    ref = reference(recorded / "run_0.mcap")
    data = (recorded / "run_0.mcap").read_bytes()
    rng = random.Random(20261215)
    for trial in range(40):
        pos, bit = rng.randrange(8, len(data)), rng.randrange(8)
        copy = copy_with(recorded, tmp_path / f"c{trial}",
                         lambda buf, pos=pos, bit=bit: buf.__setitem__(pos, buf[pos] ^ (1 << bit))
                         or buf)
        assert read_files(copy).state() != "complete", (pos, bit)
        same_messages(copy, ref)


@pytest.mark.parametrize("keep", [0.3, 0.6, 0.999])
def test_a_truncated_copy_is_never_complete_and_its_messages_are_exact(recorded, tmp_path, keep):
    copy = copy_with(recorded, tmp_path / "copy", lambda buf: buf[:int(len(buf) * keep)])
    assert read_files(copy).state() in ("TRUNCATED", "DAMAGED")
    kept = same_messages(copy, reference(recorded / "run_0.mcap"))
    assert 0 < kept <= 4000 and (kept < 4000 or keep > 0.9)  # the last cut: the summary only


def test_a_wrong_metadata_yaml_is_named_and_reindex_rewrites_it(recorded, tmp_path):
    copy = copy_with(recorded, tmp_path / "copy", lambda buf: buf)
    meta = yaml.safe_load((copy / "metadata.yaml").read_text())
    meta["rosbag2_bagfile_information"]["topics_with_message_count"][0]["message_count"] = 7
    (copy / "metadata.yaml").write_text(yaml.safe_dump(meta))
    warnings = read_files(copy).warnings
    assert len(warnings) == 1 and "/joint_states: 7 listed, 2000 in the files" in warnings[0]
    assert bag_tools("reindex", copy).returncode == 0
    assert read_files(copy).warnings == []


def write_split(folder: Path, files: int = 3, per_file: int = 500, listed: bool = True) -> int:
    """A bag split over ``files`` files by mcap's own Writer; returns the message count."""
    folder.mkdir()
    names, topics = [], []
    for k in range(files):
        name = f"split_{k}.mcap"
        names.append((name, k * per_file * 1_000_000, ((k + 1) * per_file - 1) * 1_000_000,
                       per_file))
        with open(folder / name, "wb") as stream:
            writer = Writer(stream)
            writer.start(profile="ros2")
            schema = writer.register_schema("sensor_msgs/msg/JointState", "ros2msg", b"")
            channel = writer.register_channel("/joint_states", "cdr", schema)
            for n in range(k * per_file, (k + 1) * per_file):
                t = n * 1_000_000
                writer.add_message(channel, t, serialize_message(joint_state(
                    t, JOINT_NAMES, (n, 0.0, 0.0), (0.0,) * 3, (0.0,) * 3)), t)
            writer.finish()
    topics = [("/joint_states", "sensor_msgs/msg/JointState", [], "", files * per_file)]
    if listed:
        (folder / "metadata.yaml").write_text(yaml.safe_dump(metadata_document(
            names[0][0], topics, 0, names[-1][2], names)))
    return files * per_file


def test_a_split_bag_is_read_whole_in_its_order(tmp_path):
    total = write_split(tmp_path / "split")
    bag = read_bag(tmp_path / "split")
    states = bag["/joint_states"]
    assert len(states) == total and not bag.warnings and not bag.truncated
    assert list(states.field("position")[:, 0]) == list(range(total))  # in order, all files
    out = bag_tools("info", tmp_path / "split")
    assert out.returncode == 0 and out.stdout.count(".mcap (") == 3
    assert f"Messages:          {total}" in out.stdout
    assert len(read_raw(tmp_path / "split")[0]) == total  # what replay publishes


def test_a_folder_without_metadata_is_read_in_numeric_order_with_a_warning(tmp_path):
    total = write_split(tmp_path / "split", files=12, per_file=20, listed=False)
    bag = read_bag(tmp_path / "split")
    assert list(bag["/joint_states"].field("position")[:, 0]) == list(range(total))
    assert len(bag.warnings) == 1 and "no metadata.yaml" in bag.warnings[0]
    assert bag_tools("reindex", tmp_path / "split").returncode == 0  # writes metadata.yaml
    rebuilt = yaml.safe_load((tmp_path / "split" / "metadata.yaml").read_text())
    assert rebuilt["rosbag2_bagfile_information"]["relative_file_paths"][-1] == "split_11.mcap"
    assert rebuilt["rosbag2_bagfile_information"]["message_count"] == total


def test_a_listed_file_that_is_missing_is_one_line_and_exit_2(tmp_path):
    write_split(tmp_path / "split")
    (tmp_path / "split" / "split_1.mcap").unlink()
    with pytest.raises(BagError, match="lists split_1.mcap, which is missing"):
        read_bag(tmp_path / "split")
    out = bag_tools("info", tmp_path / "split")
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("name", ["talker", "cdr_test"])
def test_rosbag2s_own_bags_are_complete_with_their_metadata_counts(name):
    folder = REALBAGS / name
    meta = yaml.safe_load((folder / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    bag = read_files(folder)
    assert bag.state() == "complete" and bag.warnings == []
    out = bag_tools("info", folder)
    assert out.returncode == 0 and f"Messages:          {meta['message_count']}" in out.stdout
    assert "QoS: reliable" in out.stdout  # rosbag2's enum numbers, printed by name


def rosbags_typestore(schema_name: str, text: str):
    """rosbags' typestore built from a ros2msg definition as the bag stores it (the type's
    text, then each dependency after a line of 80 '=' and 'MSG: pkg/msg/Type')."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store, types = get_typestore(Stores.EMPTY), {}
    name, lines = schema_name, []
    for line in text.splitlines() + ["=" * 80]:
        if line.strip() == "=" * 80:
            types.update(get_types_from_msg("\n".join(lines), name))
            name, lines = None, []
        elif name is None and line.startswith("MSG: "):
            name = line[5:].strip()
            name = name if "/msg/" in name else name.replace("/", "/msg/")
        else:
            lines.append(line)
    store.register(types)
    return store


def rosbags_flat(value, path="", out=None):
    import numpy as np

    out = {} if out is None else out
    if hasattr(value, "__dataclass_fields__"):
        for name in value.__dataclass_fields__:
            # constants (upper case: ROS field names are lower case) and rosidl's placeholder
            # of an empty message are not fields of the definition
            if name != "__msgtype__" and not name.isupper() and \
                    name != "structure_needs_at_least_one_member":
                rosbags_flat(getattr(value, name), f"{path}.{name}" if path else name, out)
    elif isinstance(value, (list, tuple, np.ndarray)):
        for i, item in enumerate(value):
            rosbags_flat(item, f"{path}.{i}", out)
    else:
        out[path] = value.item() if hasattr(value, "item") else value
    return out


@pytest.mark.parametrize("name, topics", [("cdr_test", ["/test_topic", "/array_topic"]),
                                          ("talker", ["/topic", "/rosout"])])
def test_any_type_exports_from_its_own_schema_as_rosbags_decodes_it(tmp_path, name, topics):
    """test_msgs is not installed: the values come from the schema in the bag, and each
    exported cell equals what rosbags (another library) decodes from the same schema."""
    import csv

    folder = REALBAGS / name
    out = bag_tools("export", folder, "--csv", tmp_path)
    assert out.returncode == 0, out.stderr
    with open(folder / next(p.name for p in folder.glob("*.mcap")), "rb") as stream:
        reader = make_reader(stream)
        schemas = {s.id: s for s in reader.get_summary().schemas.values()}
        expected = {}
        for schema, channel, message in reader.iter_messages(topics=topics):
            store = rosbags_typestore(schema.name, schemas[schema.id].data.decode())
            decoded = store.deserialize_cdr(message.data, schema.name)
            expected.setdefault(channel.topic, []).append(rosbags_flat(decoded))
            octets = {line.split()[1] for line in schemas[schema.id].data.decode().splitlines()
                      if line.split()[:1] and line.split()[0].split("[")[0] == "byte"}
    for topic in topics:
        with open(tmp_path / (topic.strip("/").replace("/", "_") + ".csv")) as handle:
            rows = list(csv.DictReader(handle))
        assert len(rows) == len(expected[topic]) > 0
        for row, values in zip(rows, expected[topic]):
            for path, value in values.items():
                cell = row[path]
                if isinstance(value, bool):
                    assert cell == str(value), (topic, path)
                elif isinstance(value, (int, float)):
                    field = [p for p in path.split(".") if not p.isdigit()][-1]
                    if field in octets and value < 0:  # rosbags reads ROS 2's byte (an IDL
                        value += 256  # octet, 0..255: the definition's default is 255) as int8
                    assert float(cell) == float(value), (topic, path, cell, value)
                else:
                    assert cell == str(value), (topic, path)


def test_parquet_tables_read_back_exactly(recorded, tmp_path):
    import pyarrow.parquet as pq

    out = bag_tools("export", recorded, "--out", tmp_path, "--format", "parquet")
    assert out.returncode == 0, out.stderr
    states = read_bag(recorded)["/joint_states"]
    table = pq.read_table(tmp_path / "joint_states.parquet").to_pydict()
    assert table["t_header_stamp_ns"] == states.stamp.tolist()
    for k in range(3):
        assert table[f"position.{k}"] == states.field("position")[:, k].tolist()
    assert table["name.2"][0] == "cart"


def test_a_sqlite_bag_written_by_rosbags_is_read_and_exported(tmp_path):
    """rosbag2's other storage (storage_identifier: sqlite3), written by rosbags' Writer."""
    import csv

    from rostest_util import rosbags_sqlite_bag

    folder = rosbags_sqlite_bag(tmp_path / "sqlite", 50,
                                lambda n: (["a", "b"], [n / 3, -2.5], [], []))
    out = bag_tools("info", folder)
    assert out.returncode == 0 and "Storage id:        sqlite3" in out.stdout
    assert "Messages:          100" in out.stdout and "State:             complete" in out.stdout
    assert bag_tools("export", folder, "--csv", tmp_path / "csv").returncode == 0
    with open(tmp_path / "csv" / "chatter.csv") as handle:
        assert [row["data"] for row in csv.DictReader(handle)] == [f"hi {n}" for n in range(50)]
    with open(tmp_path / "csv" / "joint_states.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert [float(r["a.position"]) for r in rows] == [n / 3 for n in range(50)]
    assert read_bag(folder)["/joint_states"].stamp.tolist() == [n * 1_000_000 for n in range(50)]


def test_service_event_topics_are_listed_as_services(tmp_path):
    """rosbag2 records a service's events on <service>/_service_event; ros2 bag info lists
    them under Services, apart from the topics."""
    path = tmp_path / "services.mcap"
    with open(path, "wb") as stream:
        writer = Writer(stream)
        writer.start(profile="ros2")
        schema = writer.register_schema("example_interfaces/srv/AddTwoInts_Event", "ros2msg",
                                        b"")
        events = writer.register_channel("/add_two_ints/_service_event", "cdr", schema)
        plain = writer.register_channel("/chatter", "cdr", schema)
        for n in range(2):
            writer.add_message(events, n, b"\x00\x01\x00\x00", n)
        writer.add_message(plain, 5, b"\x00\x01\x00\x00", 5)
        writer.finish()
    out = bag_tools("info", path)
    assert out.returncode == 0, out.stderr
    services = out.stdout.split("Services:")[1]
    assert services.splitlines()[0].strip() == "1"
    assert "Service: /add_two_ints | Type: example_interfaces/srv/AddTwoInts_Event | Count: 2" \
        in services
    assert "Topic: /chatter" in out.stdout.split("Services:")[0]
