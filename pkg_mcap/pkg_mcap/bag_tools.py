"""The bag tools a ROS user reaches for, on rosbag2 MCAP bags (split or not). No rclpy.

    python -m pkg_mcap.bag_tools info BAG
    python -m pkg_mcap.bag_tools reindex BAG
    python -m pkg_mcap.bag_tools export BAG --csv DIR [--topics T ...] [--skip-damaged]

A bag is every file its ``metadata.yaml`` lists (:mod:`pkg_mcap.bag_files`), each read whole
and checked (:mod:`pkg_mcap.mcap_file`: chunk, data-section and summary CRCs, counts).

``info`` is ``ros2 bag info``: files (one line each), total size, duration, start and end (log
time and header stamps), per topic its type, count, QoS (by name) and rate, and the bag's
state: ``complete``, ``TRUNCATED`` (a recorder killed before it closed, the readable messages
counted) or ``DAMAGED`` (each damaged part by file, offset and time range, with the messages
it held). Counts that differ from ``metadata.yaml`` are a warning naming the difference.

``reindex`` is ``ros2 bag reindex``: each truncated or damaged file is written back as a valid
file under its own name with every readable message (those after a damaged chunk too),
byte-identical, and the original kept as ``<name>.mcap.truncated`` or ``.damaged``;
``metadata.yaml`` is rebuilt from what is readable when it is missing or wrong.

``export`` writes one CSV per topic: ``t`` in seconds (the header stamp, exact to the
nanosecond; the log time where there is none), then a column per name and field
(``pendulum_1.position``; for /controller/internals one per value name). Floats are written
with ``repr`` so that they read back bit for bit. A damaged bag is refused unless
``--skip-damaged``, which says what it left out.

A missing, empty or non-MCAP path, or a listed file that is missing, exits 2 with one line.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import re
import sys
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from mcap.records import Channel, Schema
from mcap.writer import CompressionType, Writer
from pkg_common.safe_files import LinkRefused, make_dirs, open_write, write_text
from pkg_common.scripts import script_name
from pkg_common.text import escaped

from . import export
from .bag_files import BagContents, read_files
from .bag_writer import metadata_document
from .cdr import CdrError, decode_joint_state, stamp_ns
from .reader import JOINT_STATE, BagError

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

    def merge(self, count: int, first_log: int, last_log: int, first_publish: int,
              last_publish: int) -> None:
        """``count`` more messages with these time ranges."""
        self.count += count
        if self.first_log is None or first_log < self.first_log:
            self.first_log = first_log
        if self.last_log is None or last_log > self.last_log:
            self.last_log = last_log
        if self.first_publish is None or first_publish < self.first_publish:
            self.first_publish = first_publish
        if self.last_publish is None or last_publish > self.last_publish:
            self.last_publish = last_publish


@dataclass
class Scan:
    """Everything a bag's readable part holds, by topic name, over all its files."""

    bag: BagContents
    topics: dict = field(default_factory=dict)  # topic name -> _Topic
    per_file: list = field(default_factory=list)  # (McapContents, {topic: _Topic})

    @property
    def count(self) -> int:
        return sum(t.count for t in self.topics.values())


def scan(path, keep_messages: bool = False) -> Scan:
    """Read a bag's every file, counting its messages (keeping them too with
    ``keep_messages``: reindex rewrites them); raises BagError for a path that is not a bag.
    Counting holds no message: the largest decompressed chunk and a counter per topic."""
    out = Scan(read_files(path, keep_messages))
    for contents in out.bag.files:
        mine = {}
        for channel in contents.channels.values():
            schema = contents.schemas.get(channel.schema_id)
            for table in (out.topics, mine):
                table.setdefault(channel.topic, _Topic(channel, schema))
        if contents.tally is not None:
            rows = contents.tally.by_channel.items()
        else:
            rows = ((m[0], [1, m[1], m[1], m[3], m[3]]) for m in contents.messages)
        for channel_id, row in rows:
            channel = contents.channels.get(channel_id)
            if channel is not None:
                for table in (out.topics, mine):
                    table[channel.topic].merge(*row)
        out.per_file.append((contents, mine))
    return out


# rmw's enum values (rmw/types.h, Jazzy: best_available 4 for reliability and durability),
# which rosbag2 writes in metadata.yaml; later versions write the names themselves. rosbag2
# records the QoS that discovery reports, which carries no history: it writes 3 (unknown).
_QOS_NAMES = {"reliability": {0: "system_default", 1: "reliable", 2: "best_effort",
                              3: "unknown", 4: "best_available"},
              "durability": {0: "system_default", 1: "transient_local", 2: "volatile",
                             3: "unknown", 4: "best_available"},
              "history": {0: "system_default", 1: "keep_last", 2: "keep_all", 3: "unknown"}}


def _qos_name(policy: str, value) -> str:
    if isinstance(value, bool) or not isinstance(value, (int, str)):
        return "?"
    if isinstance(value, str):
        return value.lower()
    return _QOS_NAMES[policy].get(value, f"{policy} {value} (not an rmw value)")


def _qos_text(channel: Channel) -> str:
    try:
        profiles = yaml.safe_load(channel.metadata.get("offered_qos_profiles", "")) or []
    except yaml.YAMLError:
        return "?"
    if not isinstance(profiles, list):
        return "?"
    # discovery does not carry the history depth: rosbag2 records 0 then, so do we
    def history(p: dict) -> str:
        name = _qos_name("history", p.get("history"))
        name = "history unknown" if name == "unknown" else name
        return name + (f" (depth {p['depth']})" if p.get("depth") else "")

    return "; ".join(", ".join(_qos_name(k, p.get(k)) for k in ("reliability", "durability"))
                     + f", {history(p)}" for p in profiles if isinstance(p, dict)) or "?"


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


def _range(topics) -> tuple:
    logs = [t for topic in topics for t in (topic.first_log, topic.last_log) if t is not None]
    return (min(logs), max(logs)) if logs else (None, None)


def info(path) -> str:
    s = scan(path)  # counts and time ranges only
    start, end = _range(s.topics.values())
    published = [t for topic in s.topics.values() if _has_header(topic.schema)
                 for t in (topic.first_publish, topic.last_publish) if t is not None]
    bag, state = s.bag, s.bag.state()
    if state == "complete":
        state_text = "complete"
    elif state == "TRUNCATED":
        state_text = (f"TRUNCATED ({bag.truncated}): {s.count} readable messages; "
                      "scripts/bag.sh reindex makes it a valid bag")
    else:
        left_out = [d.messages for d in bag.damage]
        known = sum(n for n in left_out if n)
        state_text = (f"DAMAGED: {len(bag.damage)} damaged part(s), {known} messages known "
                      f"lost{' and more' if None in left_out else ''}; {s.count} readable "
                      "(scripts/bag.sh reindex keeps every readable one)")
    files = [f"{c.path.name} ({_size(c.size)}, {sum(t.count for t in mine.values())} "
             f"messages, {c.state()})" for c, mine in s.per_file]
    lines = [f"Files:             {files[0]}", *(f"                   {f}" for f in files[1:]),
             f"Bag size:          {_size(sum(c.size for c in bag.files))}",
             "Storage id:        " + ("sqlite3" if any(c.path.suffix == ".db3" for c in bag.files)
                                      else "mcap"),
             f"Duration:          {_time(end - start if start is not None else None)}",
             f"Start (log time):  {_time(start)}",
             f"End (log time):    {_time(end)}",
             f"Start (stamps):    {_time(min(published) if published else None)}",
             f"End (stamps):      {_time(max(published) if published else None)}",
             f"Messages:          {s.count}",
             f"State:             {state_text}"]
    attachments = [a for c in bag.files for a in getattr(c, "attachments", ())]
    metadata = [m for c in bag.files for m in getattr(c, "metadata", ())]
    lines.append(f"Attachments:       {len(attachments)}")
    lines += [f"  Attachment: {a.name} | Media type: {a.media_type} | Size: {_size(len(a.data))}"
              f" | Log time: {_time(a.log_time)}" for a in attachments]
    lines.append(f"Metadata records:  {len(metadata)}")
    lines += [f"  Metadata: {m.name} | Keys: {', '.join(sorted(m.metadata)) or '–'}"
              for m in metadata]
    lines += [f"  damaged: {d.describe()}" for d in bag.damage]
    lines += [f"Warning:           {w}" for w in bag.warnings]
    services = {name: t for name, t in s.topics.items() if "/_service_event" in name}
    lines.append("Topic information (rate from the messages' stamps):")
    for topic in sorted((t for n, t in s.topics.items() if n not in services),
                        key=lambda t: t.channel.topic):
        lines.append(_topic_line("Topic", topic))
    if services:
        lines.append(f"Services:          {len(services)}")
        for topic in sorted(services.values(), key=lambda t: t.channel.topic):
            lines.append(_topic_line("Service", topic))
    return "\n".join(lines)


def _topic_line(kind: str, topic: _Topic) -> str:
    span = (topic.last_publish - topic.first_publish) / 1e9 if topic.count > 1 else 0.0
    rate = f"{(topic.count - 1) / span:.1f} Hz" if span > 0 else "–"
    name = topic.channel.topic.removesuffix("/_service_event") if kind == "Service" else \
        topic.channel.topic
    type_name = topic.schema.name if topic.schema else "?"
    return (f"  {kind}: {name} | Type: {type_name} | Count: {topic.count} | Rate: {rate} | "
            f"QoS: {_qos_text(topic.channel)} | Serialization Format: "
            f"{topic.channel.message_encoding}")


def reindex(path, log=print) -> bool:
    """Rewrite each truncated or damaged file of a bag in place, with every readable message,
    and metadata.yaml when it is missing or wrong; False when nothing needed it."""
    s = scan(path, keep_messages=True)  # a file to rewrite is written from its messages
    folder = Path(path) if Path(path).is_dir() else None
    changed = False
    for contents, _ in s.per_file:
        if contents.complete:
            continue
        _rewrite(contents, log)
        changed = True
    meta_file = folder / "metadata.yaml" if folder is not None else None
    if meta_file is not None and (changed or not meta_file.is_file() or any(
            "metadata.yaml" in w for w in s.bag.warnings)):
        rebuilt = scan(path)
        write_text(folder, meta_file, yaml.safe_dump(_metadata(rebuilt), sort_keys=False))
        log(f"{meta_file}: written from the files ({rebuilt.count} messages)")
        changed = True
    if not changed:
        log(f"{path}: complete (every file with summary and indexes, metadata.yaml matches); "
            "left as it is")
    return changed


def _rewrite(contents, log) -> None:
    suffix = ".damaged" if contents.damage else ".truncated"
    original = contents.path.with_name(contents.path.name + suffix)
    if original.exists():
        raise BagError(f"{original} exists already; move it away first")
    contents.path.rename(original)
    try:
        with open_write(contents.path.parent, contents.path, binary=True,
                        exclusive=True) as stream:
            writer = Writer(stream, compression=CompressionType.ZSTD, enable_data_crcs=True)
            writer.start(profile="ros2", library="pkg_mcap reindex")
            schema_ids = {sid: writer.register_schema(x.name, x.encoding, x.data)
                          for sid, x in contents.schemas.items()}
            channel_ids = {cid: writer.register_channel(
                c.topic, c.message_encoding, schema_ids.get(c.schema_id, 0), dict(c.metadata))
                for cid, c in contents.channels.items()}
            kept = 0
            for channel_id, log_time, data, publish, sequence in contents.messages:
                if channel_id in channel_ids:
                    writer.add_message(channel_ids[channel_id], log_time, data, publish,
                                       sequence)
                    kept += 1
            writer.finish()
    except Exception:
        contents.path.unlink(missing_ok=True)
        original.rename(contents.path)  # nothing lost: the original is put back
        raise
    lost = ", ".join(d.describe() for d in contents.damage)
    log(f"{contents.path}: {kept} messages on {len(contents.channels)} topics written with "
        f"summary and indexes; the original is kept as {original.name}"
        + (f"; left out: {lost}" if lost else ""))


def _metadata(s: Scan) -> dict:
    topics = []
    for t in s.topics.values():
        try:
            qos = yaml.safe_load(t.channel.metadata.get("offered_qos_profiles", "")) or []
        except yaml.YAMLError:
            qos = []
        topics.append((t.channel.topic, t.schema.name if t.schema else "", qos,
                       t.channel.metadata.get("topic_type_hash", ""), t.count))
    start, end = _range(s.topics.values())
    files = []
    for contents, mine in s.per_file:
        first, last = _range(mine.values())
        files.append((contents.path.name, first or 0, last,
                      sum(t.count for t in mine.values())))
    return metadata_document(files[0][0], topics, start or 0, end, files)


SAFE_NAME_BYTES = 200  # a table's file name, before its suffix (file systems hold 255)


def _short_hash(text: str) -> str:
    return hashlib.sha1(text.encode("utf-8", "surrogateescape")).hexdigest()[:8]


def table_names(topics) -> tuple[dict, list]:
    """topic -> its table's file name (without suffix), and a line for each name that is not
    the topic's plain form: a character a file name cannot hold (NUL, a control character,
    anything but letters, digits and ``_.-``), one too long, or two topics that map to the
    same name (``/a/b`` and ``/a_b``): each then gets its own, stated, name."""
    names, notes = {}, []
    for topic in topics:
        plain = topic.strip("/").replace("/", "_")
        safe = re.sub(r"[^A-Za-z0-9_.-]", "_", plain).lstrip(".") or "topic"
        if len(safe.encode()) > SAFE_NAME_BYTES:
            safe = safe[:SAFE_NAME_BYTES - 10] + "__" + _short_hash(topic)
        if safe != plain:
            notes.append(f"{escaped(topic)}: written as {safe} (its name is not a safe file "
                         "name)")
        names[topic] = safe
    taken = defaultdict(list)
    for topic, name in names.items():
        taken[name.lower()].append(topic)  # a case-insensitive file system, too
    for group in taken.values():
        if len(group) > 1:
            for topic in group:
                names[topic] = f"{names[topic]}__{_short_hash(topic)}"
            notes.append(" and ".join(escaped(t) for t in group) + " map to the same file "
                         "name: written as " + ", ".join(names[t] for t in group))
    return names, notes


def export_csv(path, folder: Path, topics=None, log=print,
               skip_damaged: bool = False, fmt: str = "csv") -> list[Path]:
    """One table per topic in ``folder``: CSV (the lab's JointState form, any other type by
    field path, :mod:`pkg_mcap.export`) or Parquet (by field path, every type)."""
    bag = read_files(path)
    for warning in bag.warnings:
        log(f"warning: {warning}")
    if bag.damage and not skip_damaged:
        raise BagError(f"{path} is DAMAGED ({bag.damage[0].describe()}"
                       f"{'; and more' if len(bag.damage) > 1 else ''}): --skip-damaged "
                       "exports the readable messages")
    for damage in bag.damage:
        log(f"left out: {damage.describe()}")
    wanted = set(topics) if topics else None
    make_dirs(folder)
    by_topic, kinds = defaultdict(list), {}
    for topic, kind, _, message in bag.messages(topics):
        by_topic[topic].append(message)
        kinds[topic] = kind
    written = []
    chosen = [name for name in sorted(by_topic) if wanted is None or name in wanted]
    file_names, notes = table_names(chosen)
    for note in notes:
        log(f"note: {note}")
    for name in chosen:
        kind = kinds[name]
        rows, resent = _first_copies(by_topic[name])
        if resent:
            log(f"{escaped(name)}: {resent} re-sent message(s) dropped (the same stamp and "
                "bytes as an earlier one: a state the plant sent again, or the answer to it)")
        target = folder / (file_names[name] + ".csv")
        if fmt == "csv" and kind == JOINT_STATE:  # the lab's own CSV form
            header, table = _joint_state_rows(name, rows)
            _write(target, header, table)
        elif fmt == "csv" and kind == "rosgraph_msgs/msg/Clock":
            header, table = ["t", "clock"], [[export.seconds(stamp_ns(m[2]))] * 2
                                             for m in rows]
            _write(target, header, table)
        else:  # Parquet, or any other type in CSV: decoded from the schema in the bag
            try:
                header, table = export.table(bag, name, keep=_keep_set(rows))
            except Exception as err:  # noqa: BLE001 (a schema the decoder cannot read)
                log(f"skipped {escaped(name)}: cannot decode {escaped(kind)} from its schema "
                    f"({escaped(str(err))})")
                continue
            if fmt == "parquet":
                target = target.with_suffix(".parquet")
                export.write_parquet(target, header, table, export.field_types(
                    _schema_of(bag, name)))
            else:
                export.write_csv(target, header, table)
        written.append(target)
        log(f"{target}: {len(table)} rows")
    return written


def _schema_of(bag: BagContents, topic: str):
    for contents in bag.files:
        for channel in contents.channels.values():
            if channel.topic == topic:
                return contents.schemas.get(channel.schema_id)
    return None


def _keep_set(rows: list) -> set:
    return {(row[0], row[1], row[4]) for row in rows}


def _write(target: Path, header: list, table: list) -> None:
    with open_write(target.parent, target, newline="") as handle:
        out = csv.writer(handle)
        out.writerow(header)
        out.writerows(table)


def _first_copies(rows: list) -> tuple[list, int]:
    """``rows`` without the messages whose publish time (stamp) and bytes repeat an earlier
    one's; and how many those were."""
    seen, out = set(), []
    for row in rows:
        key = (row[3], row[2])
        if key not in seen:
            seen.add(key)
            out.append(row)
    return out, len(rows) - len(out)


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
        row = [export.seconds(stamp)]
        for joint, k, _ in columns:
            i = index.get(joint)
            values = arrays[k]
            row.append(repr(float(values[i])) if i is not None and len(values) == len(names)
                       else "")
        table.append(row)
    return ["t", *(c[2] for c in columns)], table


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog=script_name(), description="info, reindex and export of rosbag2 bags (MCAP, "
        "split or not, and SQLite3), every file read and checked.")
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("info", help="like ros2 bag info").add_argument("bag")
    sub.add_parser("reindex", help="like ros2 bag reindex").add_argument("bag")
    tables = sub.add_parser("export", help="one CSV (or Parquet) table per topic")
    tables.add_argument("bag")
    tables.add_argument("--csv", "--out", dest="csv", type=Path, required=True, metavar="DIR")
    tables.add_argument("--format", choices=("csv", "parquet"), default="csv")
    tables.add_argument("--topics", nargs="+", default=None)
    tables.add_argument("--skip-damaged", action="store_true",
                        help="export a damaged bag's readable messages (else refused)")
    args = parser.parse_args(argv)
    try:
        if args.command == "info":
            text = info(args.bag)
            print("\n".join(map(escaped, text.split("\n"))))  # a bag's strings are data
            if "State:             DAMAGED" in text:
                return 1  # a script must not take a damaged bag for a good one
        elif args.command == "reindex":
            reindex(args.bag, log=lambda m: print(escaped(m), file=sys.stderr))
        else:
            if args.csv.exists() and not args.csv.is_dir():
                raise BagError(f"--csv {args.csv} exists and is not a folder")
            export_csv(args.bag, args.csv, args.topics,
                       log=lambda m: print(escaped(m), file=sys.stderr),
                       skip_damaged=args.skip_damaged, fmt=args.format)
    except BagError as err:
        print(f"error: {escaped(err)}", file=sys.stderr)
        return 2
    except LinkRefused as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except OSError as err:
        print(f"error: {err.filename or args.bag}: {err.strerror or err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
