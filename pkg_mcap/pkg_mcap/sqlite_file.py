"""One rosbag2 SQLite3 storage file (``.db3``) as the records an MCAP file would hold. No rclpy.

rosbag2's other storage: a ``topics`` table (name, type, serialization format, offered QoS),
a ``messages`` table (topic, receive timestamp, CDR bytes) and, from Iron on, a
``message_definitions`` table (the definitions the bag carries; for an older bag the installed
interfaces give them). The file is opened read-only and immutable: reading never writes a
journal or a lock beside it. A file SQLite cannot read is one error naming it (McapError); a
file holds no chunk CRCs, so nothing else in it can be found damaged.
"""

from __future__ import annotations

import sqlite3
from pathlib import Path
from urllib.parse import quote

from mcap.records import Channel, Schema

from .mcap_file import McapContents, McapError, Tally
from .msgdefs import DefinitionError, definition_text

SQLITE_MAGIC = b"SQLite format 3\x00"


def is_sqlite(path: Path) -> bool:
    try:
        with open(path, "rb") as handle:
            return handle.read(len(SQLITE_MAGIC)) == SQLITE_MAGIC
    except OSError:
        return False


def _rows(db, table: str) -> list[dict]:
    cursor = db.execute(f"SELECT * FROM {table}")  # noqa: S608 - a fixed table name
    names = [d[0] for d in cursor.description]
    return [dict(zip(names, row)) for row in cursor]


def _definition(type_name: str, carried: dict) -> bytes:
    if type_name in carried:
        return carried[type_name].encode()
    try:
        return definition_text(type_name).encode()
    except DefinitionError:
        return b""  # not carried, not installed: the bytes are still the messages


def read_db3(path, keep_messages: bool = True) -> McapContents:
    """Every topic and message of the ``.db3`` file at ``path``, in receive-time order (or,
    without ``keep_messages``, their counts and time ranges per topic)."""
    path = Path(path)
    out = McapContents(path, path.stat().st_size, tally=None if keep_messages else Tally())
    uri = f"file:{quote(str(path.resolve()))}?mode=ro&immutable=1"
    try:
        db = sqlite3.connect(uri, uri=True)
    except sqlite3.Error as err:
        raise McapError(f"{path}: not a readable SQLite3 file ({err})") from None
    try:
        tables = {row[0] for row in db.execute("SELECT name FROM sqlite_master "
                                               "WHERE type = 'table'")}
        if not {"topics", "messages"} <= tables:
            raise McapError(f"{path}: an SQLite3 file without rosbag2's topics and messages "
                            "tables")
        carried = {}
        if "message_definitions" in tables:
            carried = {row["topic_type"]: row["encoded_message_definition"]
                       for row in _rows(db, "message_definitions")
                       if row.get("encoding") == "ros2msg"}
        for row in _rows(db, "topics"):
            topic_id, type_name = int(row["id"]), str(row["type"])
            out.schemas[topic_id] = Schema(id=topic_id, name=type_name, encoding="ros2msg",
                                           data=_definition(type_name, carried))
            qos = row.get("offered_qos_profiles") or ""
            out.channels[topic_id] = Channel(
                id=topic_id, schema_id=topic_id, topic=str(row["name"]),
                message_encoding=str(row.get("serialization_format") or "cdr"),
                metadata={"offered_qos_profiles": qos if isinstance(qos, str) else ""})
        if out.tally is not None:  # counted by SQLite, nothing read
            for topic_id, count, first, last in db.execute(
                    "SELECT topic_id, count(*), min(timestamp), max(timestamp) FROM messages "
                    "GROUP BY topic_id"):
                out.tally.by_channel[int(topic_id)] = [int(count), int(first), int(last),
                                                       int(first), int(last)]
        else:
            for sequence, (topic_id, timestamp, data) in enumerate(db.execute(
                    "SELECT topic_id, timestamp, data FROM messages ORDER BY timestamp, id")):
                out.messages.append((int(topic_id), int(timestamp), bytes(data),
                                     int(timestamp), sequence))
    except sqlite3.Error as err:
        raise McapError(f"{path}: cannot read this SQLite3 file ({err})") from None
    finally:
        db.close()
    out.footer = True  # a database is whole: no chunk, no footer to lose
    return out
