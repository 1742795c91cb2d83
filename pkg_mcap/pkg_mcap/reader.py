"""Read a bag (rosbag2 folder or .mcap file) into numpy arrays, by topic and joint name.

Pure Python on the ``mcap`` stream reader, no rclpy. A truncated file (a recorder killed before
it finished) is read up to its last complete record and reported as truncated.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path

import numpy as np
import yaml
import zstandard
from mcap.data_stream import ReadDataStream
from mcap.records import Channel, Chunk, Footer, Message, Schema
from mcap.stream_reader import StreamReader
from pkg_common.wire import JointStateWire

from .cdr import decode_joint_state, stamp_ns

MCAP_MAGIC = b"\x89MCAP0\r\n"
JOINT_STATE = "sensor_msgs/msg/JointState"
CLOCK = "rosgraph_msgs/msg/Clock"
_RECORD = struct.Struct("<BQ")  # opcode, length
_MESSAGE = struct.Struct("<HIQQ")  # channel id, sequence, log time, publish time


class BagError(Exception):
    """A bag that cannot be read at all: missing, not MCAP, or empty."""


@dataclass
class TopicSeries:
    topic: str
    type: str
    log_time: np.ndarray  # [ns] time of receipt
    stamp: np.ndarray  # [ns] header stamp (Clock: its time; other types: log_time)
    names: tuple = ()  # JointState: the union of the joint/value names, in order of appearance
    arrays: dict = field(default_factory=dict)  # 'position' | 'velocity' | 'effort' -> (N, k)
    raw: list = field(default_factory=list)  # undecoded messages of other types

    @property
    def t(self) -> np.ndarray:
        """Header stamps in seconds."""
        return self.stamp / 1e9

    def field(self, name: str) -> np.ndarray:
        return self.arrays[name]

    def signal(self, field_name: str, name: str) -> np.ndarray:
        """One column, e.g. signal('position', 'pendulum_1') or signal('position', 'alpha')."""
        if name not in self.names:
            raise KeyError(f"{self.topic} has no '{name}' (it has {list(self.names)})")
        return self.arrays[field_name][:, self.names.index(name)]

    def __len__(self) -> int:
        return len(self.log_time)


@dataclass
class Bag:
    path: Path
    topics: dict  # name -> TopicSeries
    truncated: bool = False
    problem: str = ""  # what stopped the read early
    metadata: dict = field(default_factory=dict)

    def counts(self) -> dict:
        return {name: len(series) for name, series in self.topics.items()}

    def __getitem__(self, topic: str) -> TopicSeries:
        if topic not in self.topics:
            raise KeyError(f"{self.path} has no topic {topic} (it has {sorted(self.topics)})")
        return self.topics[topic]


def resolve(path) -> tuple[Path, dict]:
    """(the .mcap file, metadata.yaml content or {}) of a bag folder or an .mcap file."""
    path = Path(path)
    if not path.exists():
        raise BagError(f"{path}: no such file or folder")
    if path.is_file():
        return path, {}
    meta = {}
    meta_file = path / "metadata.yaml"
    if meta_file.is_file():
        try:
            meta = yaml.safe_load(meta_file.read_text()) or {}
            files = meta["rosbag2_bagfile_information"]["relative_file_paths"]
            candidates = [path / Path(f).name for f in files]
        except (yaml.YAMLError, KeyError, TypeError):
            candidates = []
    else:
        candidates = []
    candidates = [c for c in candidates if c.is_file()] or sorted(path.glob("*.mcap"))
    if not candidates:
        raise BagError(f"{path}: a folder with no .mcap file")
    return candidates[0], meta


def _chunk_data(chunk: Chunk) -> bytes:
    if chunk.compression == "zstd":
        return zstandard.decompress(chunk.data, chunk.uncompressed_size)
    if chunk.compression == "lz4":
        import lz4.frame

        return lz4.frame.decompress(chunk.data)
    if chunk.compression == "":
        return chunk.data
    raise BagError(f"chunk compression '{chunk.compression}' is not supported")


def _chunk_records(chunk: Chunk):
    """The records of a chunk: Schema and Channel objects, and messages as (channel_id,
    log_time, data, publish_time, sequence) tuples.

    mcap's StreamReader parses each message field by field: 1.9 s of the 5.6 s that the
    analysis of a 20 s run took (cProfile); this loop takes about 0.2 s for the same chunks."""
    data = _chunk_data(chunk)
    pos, end = 0, len(data)
    while pos + 9 <= end:
        opcode, length = _RECORD.unpack_from(data, pos)
        pos += 9
        if pos + length > end:
            raise ValueError("a record runs past the end of its chunk")
        if opcode == 0x05:
            channel_id, sequence, log_time, publish_time = _MESSAGE.unpack_from(data, pos)
            yield channel_id, log_time, data[pos + 22:pos + length], publish_time, sequence
        elif opcode in (0x03, 0x04):
            record_stream = ReadDataStream(BytesIO(data[pos:pos + length]))
            yield (Schema.read(record_stream) if opcode == 0x03 else Channel.read(record_stream))
        pos += length


def records(stream):
    """Every record of an MCAP stream, chunks opened; messages as (channel_id, log_time, data,
    publish_time, sequence) tuples, other records as mcap's record objects."""
    for record in StreamReader(stream, skip_magic=False, emit_chunks=True).records:
        if isinstance(record, Chunk):
            yield from _chunk_records(record)
        elif isinstance(record, Message):
            yield (record.channel_id, record.log_time, record.data, record.publish_time,
                   record.sequence)
        else:
            yield record


class _Collector:
    def __init__(self, topic: str, type_name: str):
        self.topic, self.type = topic, type_name
        self.log_time, self.data = [], []

    def add(self, log_time: int, data: bytes) -> None:
        self.log_time.append(log_time)
        self.data.append(data)

    def series(self) -> TopicSeries:
        out = TopicSeries(self.topic, self.type, np.array(self.log_time, dtype=np.int64),
                          np.array(self.log_time, dtype=np.int64))
        if self.type == JOINT_STATE:
            stamps, names, arrays = _joint_states(self.data)
            out.stamp, out.names, out.arrays = stamps, names, arrays
        elif self.type == CLOCK:
            out.stamp = np.array([stamp_ns(d) for d in self.data], dtype=np.int64)
        else:
            out.raw = self.data
        return out


def _joint_states(datas: list):
    """(stamps, names, arrays) of JointState messages. When they all share one shape (the
    graph's case) they are decoded column-wise with numpy; else message by message."""
    if not datas:
        return np.zeros(0, dtype=np.int64), (), {f: np.zeros((0, 0)) for f in FIELDS}
    _, names, *first = decode_joint_state(datas[0])
    lengths = [len(a) for a in first]
    if any(n not in (0, len(names)) for n in lengths):
        return _joint_states_one_by_one(datas)
    wire = JointStateWire(names, *lengths)
    table = _same_shape(datas, wire)
    if table is None:
        return _joint_states_one_by_one(datas)
    stamps = table[:, 4:8].copy().view("<i4")[:, 0].astype(np.int64) * 1_000_000_000 + \
        table[:, 8:12].copy().view("<u4")[:, 0]
    arrays = {}
    for field_name, offset, count in zip(FIELDS, wire.array_offsets, wire.lengths):
        if count == 0:  # e.g. the empty velocity of a command: no values, NaN
            arrays[field_name] = np.full((len(datas), len(names)), np.nan)
            continue
        block = np.ascontiguousarray(table[:, offset:offset + 8 * count])
        arrays[field_name] = block.view("<f8").reshape(len(datas), count)
    return stamps, tuple(names), arrays


def _same_shape(datas: list, wire: JointStateWire):
    """All messages as rows of one (N, size) byte table, or None when one differs."""
    size = wire.size
    if any(len(d) < size for d in datas):
        return None
    table = np.frombuffer(b"".join(d[:size] for d in datas), dtype=np.uint8).reshape(-1, size)
    if not (table[:, :4] == np.frombuffer(b"\x00\x01\x00\x00", np.uint8)).all():
        return None
    for start, end, block in wire.checked:
        if not (table[:, start:end] == np.frombuffer(block, np.uint8)).all():
            return None
    return table


FIELDS = ("position", "velocity", "effort")


def _joint_states_one_by_one(datas: list):
    rows = [decode_joint_state(d) for d in datas]
    stamps = np.array([r[0] for r in rows], dtype=np.int64)
    names: list[str] = []
    for row_names in dict.fromkeys(tuple(r[1]) for r in rows):
        names += [x for x in row_names if x not in names]
    index = {name: i for i, name in enumerate(names)}
    arrays = {}
    for k, field_name in enumerate(FIELDS):
        table = np.full((len(rows), len(names)), np.nan)
        for i, (_, row_names, *values) in enumerate(rows):
            if len(values[k]) == len(row_names):
                table[i, [index[x] for x in row_names]] = values[k]
        arrays[field_name] = table
    return stamps, tuple(names), arrays


def read_bag(path, topics=None) -> Bag:
    """Load ``topics`` (default: all) of the bag at ``path``."""
    mcap_file, meta = resolve(path)
    with open(mcap_file, "rb") as stream:
        if stream.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
            raise BagError(f"{mcap_file}: not an MCAP file (bad magic bytes)")
        stream.seek(0)
        schemas, channels, collectors = {}, {}, {}
        truncated, problem, footer = False, "", False
        wanted = set(topics) if topics else None
        try:
            for record in records(stream):
                if type(record) is tuple:
                    collector = collectors.get(record[0])
                    if collector is not None:
                        collector.add(record[1], record[2])
                elif isinstance(record, Channel):
                    channels[record.id] = record
                    if (wanted is None or record.topic in wanted) and \
                            record.id not in collectors:
                        schema = schemas.get(record.schema_id)
                        collectors[record.id] = _Collector(
                            record.topic, schema.name if schema else "")
                elif isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Footer):
                    footer = True
        except Exception as err:  # noqa: BLE001 (McapError, EOF, struct, CDR, and the zstd or
            # lz4 errors of a chunk cut in the middle: all mean "the file ends here")
            truncated, problem = True, f"{type(err).__name__}: {err}"
        if not footer and not truncated:
            truncated, problem = True, "the file ends before its footer"
    if not channels and truncated:
        raise BagError(f"{mcap_file}: no readable MCAP records ({problem})")
    series = {c.topic: c.series() for c in collectors.values()}
    return Bag(Path(path), series, truncated, problem, meta)


@dataclass(frozen=True)
class RawMessage:
    log_time: int  # [ns]
    topic: str
    type: str
    data: bytes  # CDR, as recorded
    transient_local: bool  # the durability the recorded publishers offered


def read_raw(path, topics=None) -> tuple[list[RawMessage], bool]:
    """Every message (of ``topics``) as recorded, sorted by log time; and whether truncated."""
    mcap_file, _ = resolve(path)
    wanted = set(topics) if topics else None
    schemas, channels, out = {}, {}, []
    truncated = False
    with open(mcap_file, "rb") as stream:
        if stream.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
            raise BagError(f"{mcap_file}: not an MCAP file (bad magic bytes)")
        stream.seek(0)
        try:
            for record in records(stream):
                if type(record) is tuple:
                    if record[0] in channels:
                        topic, type_name, transient = channels[record[0]]
                        out.append(RawMessage(record[1], topic, type_name, record[2],
                                              transient))
                elif isinstance(record, Channel) and (wanted is None or record.topic in wanted):
                    schema = schemas.get(record.schema_id)
                    qos = record.metadata.get("offered_qos_profiles", "")
                    channels[record.id] = (record.topic, schema.name if schema else "",
                                           "transient_local" in qos)
                elif isinstance(record, Schema):
                    schemas[record.id] = record
        except Exception:  # noqa: BLE001 (a truncated file: keep what was complete)
            truncated = True
    out.sort(key=lambda m: m.log_time)
    return out, truncated
