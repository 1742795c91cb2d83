"""The bag tools a ROS user reaches for, on the lab's rosbag2 MCAP bags. No rclpy.

    python -m pkg_mcap.bag_tools info BAG
    python -m pkg_mcap.bag_tools reindex BAG
    python -m pkg_mcap.bag_tools export BAG --csv DIR [--topics T ...]

``info`` is ``ros2 bag info``: files, size, duration, start and end (log time and header
stamps), per topic its type, count, QoS and rate, and whether the bag is complete or truncated
(a recorder killed before it closed), with the readable messages counted.

``reindex`` is ``ros2 bag reindex``: a killed recording has no summary and no indexes, which
readers such as PlotJuggler's need. The complete part is written back as a valid bag under the
original name (summary, statistics, chunk and message indexes, metadata.yaml with the real
counts), messages byte-identical; the killed file is kept as ``<name>.mcap.truncated``.

``export`` writes one CSV per topic: ``t`` in seconds (the header stamp, exact to the
nanosecond; the log time where there is none), then a column per name and field
(``pendulum_1.position``; for /controller/internals one per value name). Floats are written
with ``repr`` so that they read back bit for bit.

A missing, empty or non-MCAP path exits 2 with one line.
"""

from __future__ import annotations

import argparse
import csv
import sys
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from mcap.records import Channel, Footer, Metadata, Schema
from mcap.writer import CompressionType, Writer

from .bag_writer import ROS_DISTRO, metadata_document
from .cdr import CdrError, decode_joint_state, stamp_ns
from .reader import JOINT_STATE, MCAP_MAGIC, BagError, records, resolve

INTERNALS = "/controller/internals"


@dataclass
class _Topic:
    channel: Channel
    schema: Schema | None
    count: int = 0
    first_log: int | None = None
    last_log: int | None = None
    first_publish: int | None = None  # publish time: the header stamp, as recorded
    last_publish: int | None = None


@dataclass
class Scan:
    """Everything a bag's complete part holds, read record by record."""

    file: Path
    folder_meta: dict
    schemas: dict = field(default_factory=dict)
    topics: dict = field(default_factory=dict)  # channel id -> _Topic
    messages: list = field(default_factory=list)  # (channel_id, log, data, publish, seq)
    metadata: list = field(default_factory=list)
    complete: bool = False
    problem: str = ""

    @property
    def count(self) -> int:
        return sum(t.count for t in self.topics.values())


def scan(path, keep_messages: bool = False) -> Scan:
    """Read a bag up to its last complete record; raises BagError for a path that is not one."""
    mcap_file, meta = resolve(path)
    if mcap_file.stat().st_size == 0:
        raise BagError(f"{mcap_file}: an empty file")
    out = Scan(mcap_file, meta)
    with open(mcap_file, "rb") as stream:
        if stream.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
            raise BagError(f"{mcap_file}: not an MCAP file (bad magic bytes)")
        stream.seek(0)
        try:
            for record in records(stream):
                if type(record) is tuple:
                    topic = out.topics.get(record[0])
                    if topic is None:
                        continue
                    topic.count += 1
                    log_time = record[1]
                    if topic.first_log is None or log_time < topic.first_log:
                        topic.first_log = log_time
                    if topic.last_log is None or log_time > topic.last_log:
                        topic.last_log = log_time
                    publish = record[3]
                    if topic.first_publish is None or publish < topic.first_publish:
                        topic.first_publish = publish
                    if topic.last_publish is None or publish > topic.last_publish:
                        topic.last_publish = publish
                    if keep_messages:
                        out.messages.append(record)
                elif isinstance(record, Schema):
                    out.schemas.setdefault(record.id, record)
                elif isinstance(record, Channel) and record.id not in out.topics:
                    out.topics[record.id] = _Topic(record, out.schemas.get(record.schema_id))
                elif isinstance(record, Metadata):
                    out.metadata.append(record)
                elif isinstance(record, Footer):
                    out.complete = True
        except Exception as err:  # noqa: BLE001 (every way a cut file ends: see reader)
            out.problem = f"{type(err).__name__}: {err}"
    if not out.complete and not out.problem:
        out.problem = "the file ends before its footer"
    if not out.topics and not out.complete:
        raise BagError(f"{mcap_file}: no readable MCAP records ({out.problem})")
    return out


def _qos_text(channel: Channel) -> str:
    try:
        profiles = yaml.safe_load(channel.metadata.get("offered_qos_profiles", "")) or []
    except yaml.YAMLError:
        return "?"
    # discovery does not carry the history depth: rosbag2 records 0 then, so do we
    return "; ".join(f"{p.get('reliability')}, {p.get('durability')}, {p.get('history')}"
                     + (f" {p.get('depth')}" if p.get("depth") else "") for p in profiles) or "?"


def _has_header(schema: Schema | None) -> bool:
    """Whether the recorded definition starts with a Header (publish time = its stamp)."""
    if schema is None:
        return False
    for line in schema.data.decode(errors="replace").splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            return line.split()[0] in ("std_msgs/Header", "Header", "std_msgs/msg/Header")
    return False


def _time(ns: int | None) -> str:
    return "–" if ns is None else f"{ns // 1_000_000_000}.{ns % 1_000_000_000:09d} s"


def _size(n: int) -> str:
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n:.1f} {unit}" if unit != "B" else f"{n} B"
        n /= 1024
    return f"{n} B"


def info(path) -> str:
    s = scan(path)  # counts and time ranges only: no message is kept
    logs = [t for topic in s.topics.values() for t in (topic.first_log, topic.last_log)
            if t is not None]
    start, end = (min(logs), max(logs)) if logs else (None, None)
    published = [t for topic in s.topics.values() if _has_header(topic.schema)
                 for t in (topic.first_publish, topic.last_publish) if t is not None]
    lines = [f"Files:             {s.file.name}",
             f"Bag size:          {_size(s.file.stat().st_size)}",
             "Storage id:        mcap",
             f"Duration:          {_time(end - start if logs else None)}",
             f"Start (log time):  {_time(start)}",
             f"End (log time):    {_time(end)}",
             f"Start (stamps):    {_time(min(published) if published else None)}",
             f"End (stamps):      {_time(max(published) if published else None)}",
             f"Messages:          {s.count}",
             "State:             " + ("complete" if s.complete else
                                      f"TRUNCATED ({s.problem}): {s.count} readable messages; "
                                      "scripts/bag.sh reindex makes it a valid bag"),
             "Topic information (rate from the messages' stamps):"]
    for topic in sorted(s.topics.values(), key=lambda t: t.channel.topic):
        span = (topic.last_publish - topic.first_publish) / 1e9 if topic.count > 1 else 0.0
        rate = f"{(topic.count - 1) / span:.1f} Hz" if span > 0 else "–"
        kind = topic.schema.name if topic.schema else "?"
        lines.append(f"  Topic: {topic.channel.topic} | Type: {kind} | Count: {topic.count} | "
                     f"Rate: {rate} | QoS: {_qos_text(topic.channel)} | "
                     f"Serialization Format: {topic.channel.message_encoding}")
    return "\n".join(lines)


def reindex(path, log=print) -> bool:
    """Rewrite a truncated bag in place; False (and nothing touched) when it is complete."""
    s = scan(path, keep_messages=True)
    if s.complete:
        log(f"{s.file}: complete (summary and indexes present); left as it is")
        return False
    killed = s.file.with_name(s.file.name + ".truncated")
    if killed.exists():
        raise BagError(f"{killed} exists already; move it away first")
    s.file.rename(killed)
    try:
        with open(s.file, "wb") as stream:
            writer = Writer(stream, compression=CompressionType.ZSTD)
            writer.start(profile="ros2", library="pkg_mcap reindex")
            schema_ids = {sid: writer.register_schema(x.name, x.encoding, x.data)
                          for sid, x in s.schemas.items()}
            channel_ids = {cid: writer.register_channel(
                t.channel.topic, t.channel.message_encoding,
                schema_ids.get(t.channel.schema_id, 0), dict(t.channel.metadata))
                for cid, t in s.topics.items()}
            for channel_id, log_time, data, publish, sequence in s.messages:
                writer.add_message(channel_ids[channel_id], log_time, data, publish, sequence)
            document = _metadata(s)
            writer.add_metadata("rosbag2", {"serialized_metadata": yaml.safe_dump(
                document, sort_keys=False), "ROS_DISTRO": ROS_DISTRO})
            writer.finish()
    except Exception:
        s.file.unlink(missing_ok=True)
        killed.rename(s.file)  # nothing lost: the killed file is put back
        raise
    folder = s.file.parent
    if (folder / "metadata.yaml").exists() or s.folder_meta:
        (folder / "metadata.yaml").write_text(yaml.safe_dump(document, sort_keys=False))
    log(f"{s.file}: {s.count} messages on {len(s.topics)} topics written with summary and "
        f"indexes; the killed file is kept as {killed.name}")
    return True


def _metadata(s: Scan) -> dict:
    topics = []
    for t in s.topics.values():
        try:
            qos = yaml.safe_load(t.channel.metadata.get("offered_qos_profiles", "")) or []
        except yaml.YAMLError:
            qos = []
        topics.append((t.channel.topic, t.schema.name if t.schema else "", qos,
                       t.channel.metadata.get("topic_type_hash", ""), t.count))
    logs = [x for t in s.topics.values() for x in (t.first_log, t.last_log) if x is not None]
    return metadata_document(s.file.name, topics, min(logs) if logs else 0,
                             max(logs) if logs else None)


def _csv_name(topic: str) -> str:
    return topic.strip("/").replace("/", "_") + ".csv"


def export_csv(path, folder: Path, topics=None, log=print) -> list[Path]:
    s = scan(path, keep_messages=True)
    wanted = set(topics) if topics else None
    folder.mkdir(parents=True, exist_ok=True)
    by_channel = defaultdict(list)
    for message in s.messages:
        by_channel[message[0]].append(message)
    written = []
    for channel_id, topic in s.topics.items():
        name, kind = topic.channel.topic, topic.schema.name if topic.schema else ""
        if wanted is not None and name not in wanted:
            continue
        rows = by_channel.get(channel_id, [])
        if kind == JOINT_STATE:
            header, table = _joint_state_rows(name, rows)
        elif kind == "rosgraph_msgs/msg/Clock":
            header, table = ["t", "clock"], [[_seconds(stamp_ns(m[2]))] * 2 for m in rows]
        else:
            log(f"skipped {name}: no CSV form for {kind}")
            continue
        target = folder / _csv_name(name)
        with open(target, "w", newline="") as handle:
            out = csv.writer(handle)
            out.writerow(header)
            out.writerows(table)
        written.append(target)
        log(f"{target}: {len(table)} rows")
    return written


def _seconds(ns: int) -> str:
    sign, ns = ("-", -ns) if ns < 0 else ("", ns)
    return f"{sign}{ns // 1_000_000_000}.{ns % 1_000_000_000:09d}"


def _joint_state_rows(topic: str, rows: list):
    decoded = []
    for _, log_time, data, _, _ in rows:
        try:
            stamp, names, *arrays = decode_joint_state(data)
        except CdrError:
            stamp, names, arrays = log_time, [], [(), (), ()]
        decoded.append((stamp, names, arrays))
    fields = ("position",) if topic == INTERNALS else ("position", "velocity", "effort")
    columns: list[tuple[str, int, str]] = []  # (name, field index, header)
    for _, names, arrays in decoded:
        for k, fname in enumerate(fields):
            if len(arrays[k]) != len(names):
                continue
            for joint in names:
                head = joint if topic == INTERNALS else f"{joint}.{fname}"
                if all(head != c[2] for c in columns):
                    columns.append((joint, k, head))
    table = []
    for stamp, names, arrays in decoded:
        index = {joint: i for i, joint in enumerate(names)}
        row = [_seconds(stamp)]
        for joint, k, _ in columns:
            i = index.get(joint)
            values = arrays[k]
            row.append(repr(float(values[i])) if i is not None and len(values) == len(names)
                       else "")
        table.append(row)
    return ["t", *(c[2] for c in columns)], table


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description="info, reindex and export of MCAP bags")
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("info", help="like ros2 bag info").add_argument("bag")
    sub.add_parser("reindex", help="like ros2 bag reindex").add_argument("bag")
    export = sub.add_parser("export", help="one CSV per topic")
    export.add_argument("bag")
    export.add_argument("--csv", type=Path, required=True, metavar="DIR")
    export.add_argument("--topics", nargs="+", default=None)
    args = parser.parse_args(argv)
    try:
        if args.command == "info":
            print(info(args.bag))
        elif args.command == "reindex":
            reindex(args.bag, log=lambda m: print(m, file=sys.stderr))
        else:
            if args.csv.exists() and not args.csv.is_dir():
                raise BagError(f"--csv {args.csv} exists and is not a folder")
            export_csv(args.bag, args.csv, args.topics, log=lambda m: print(m, file=sys.stderr))
    except BagError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except OSError as err:
        print(f"error: {err.filename or args.bag}: {err.strerror or err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
