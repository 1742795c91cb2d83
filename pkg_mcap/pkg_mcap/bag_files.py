"""Which files a bag is, as rosbag2 says, and all of them read and checked. No rclpy.

A bag folder with ``metadata.yaml`` is the files it lists, in that order (a listed file that
is missing is an error); without one, the folder's ``<name>_<N>.mcap`` files in numeric order
(with a warning saying so); one ``.mcap`` path is that file. Each file is read whole and
checked by :mod:`pkg_mcap.mcap_file`.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from .mcap_file import McapError, read_mcap
from .sqlite_file import is_sqlite, read_db3

_NUMBERED = re.compile(r"(.*)_(\d+)\.(mcap|db3)$")


class BagError(Exception):
    """A bag that cannot be read at all: missing, not MCAP, or empty."""


@dataclass
class BagContents:
    path: Path
    files: list  # McapContents, in the bag's order
    metadata: dict = field(default_factory=dict)  # metadata.yaml, or {}
    warnings: list = field(default_factory=list)

    @property
    def damage(self) -> list:
        return [d for f in self.files for d in f.damage]

    @property
    def truncated(self) -> str:
        return next((f"{f.path.name}: {f.truncated or 'the file ends before its footer'}"
                     for f in self.files if f.truncated or not f.footer), "")

    def state(self) -> str:
        if self.damage:
            return "DAMAGED"
        return "TRUNCATED" if self.truncated else "complete"

    def messages(self, topics=None):
        """(topic, type, channel, message tuple) of every message, file by file."""
        wanted = set(topics) if topics else None
        for contents in self.files:
            for message in contents.messages:
                channel = contents.channels.get(message[0])
                if channel is None or (wanted is not None and channel.topic not in wanted):
                    continue
                schema = contents.schemas.get(channel.schema_id)
                yield channel.topic, schema.name if schema else "", channel, message


def _listed(folder: Path, meta: dict) -> list[Path] | None:
    try:
        files = meta["rosbag2_bagfile_information"]["relative_file_paths"]
    except (KeyError, TypeError):
        return None
    if not isinstance(files, list) or not files:
        return None
    return [folder / Path(str(f)).name for f in files]


def bag_files(path) -> tuple[list[Path], dict, list[str]]:
    """(the bag's files in order, metadata.yaml's content or {}, warnings)."""
    path = Path(path)
    if not path.exists():
        raise BagError(f"{path}: no such file or folder")
    if path.is_file():  # one storage file, .mcap or .db3, as `ros2 bag info` takes it
        return [path], {}, []
    meta, warnings = {}, []
    meta_file = path / "metadata.yaml"
    if meta_file.is_file():
        try:
            meta = yaml.safe_load(meta_file.read_text()) or {}
        except yaml.YAMLError as err:
            warnings.append(f"{meta_file}: not YAML ({str(err).splitlines()[0]}); reading the "
                            "folder's .mcap files instead")
        info = meta.get("rosbag2_bagfile_information", {}) if isinstance(meta, dict) else {}
        storage = info.get("storage_identifier") if isinstance(info, dict) else None
        if storage and storage not in ("mcap", "sqlite3"):
            raise BagError(f"{path}: a {storage} bag; this tool reads MCAP and SQLite3 bags")
        listed = _listed(path, meta)
        if listed is not None:
            missing = [f.name for f in listed if not f.is_file()]
            if missing:
                raise BagError(f"{path}: metadata.yaml lists {', '.join(missing)}, which "
                               f"{'is' if len(missing) == 1 else 'are'} missing")
            return listed, meta, warnings
        if meta:
            warnings.append(f"{meta_file} lists no files; reading the folder's .mcap files")
    files = _numbered(path, "*.mcap") or _numbered(path, "*.db3")
    if not files:
        raise BagError(f"{path}: a folder with no .mcap or .db3 file")
    if not meta_file.is_file():
        warnings.append(f"{path} has no metadata.yaml: reading its {len(files)} "
                        f"{files[0].suffix} file(s) in numeric order ("
                        + ", ".join(p.name for p in files) + ")")
    return files, meta, warnings


def _numbered(folder: Path, pattern: str) -> list[Path]:
    """The folder's storage files of ``pattern``, rosbag2's numbered ones in numeric order."""
    numbered = sorted(((int(m.group(2)), p) for p in folder.glob(pattern)
                       if (m := _NUMBERED.match(p.name))), key=lambda item: item[0])
    return [p for _, p in numbered] or sorted(folder.glob(pattern))


def read_files(path, keep_messages: bool = True) -> BagContents:
    """Every file of the bag at ``path``, read and checked; raises BagError. Without
    ``keep_messages`` the messages are counted, not kept (``McapContents.tally``)."""
    files, meta, warnings = bag_files(path)
    contents = []
    for file in files:
        try:
            contents.append(read_db3(file, keep_messages) if is_sqlite(file)
                            else read_mcap(file, keep_messages))
        except McapError as err:
            raise BagError(str(err)) from None
        except OSError as err:
            raise BagError(f"{file}: {err.strerror or err}") from None
    bag = BagContents(Path(path), contents, meta if isinstance(meta, dict) else {}, warnings)
    if not any(c.channels for c in contents) and (bag.truncated or bag.damage):
        problem = bag.truncated or bag.damage[0].describe()
        raise BagError(f"{path}: no readable MCAP records ({problem})")
    _check_metadata(bag)
    return bag


def message_counts(bag: BagContents) -> dict:
    counts: dict = {}
    for f in bag.files:
        for channel_id, n in f.channel_counts().items():
            channel = f.channels.get(channel_id)
            if channel is not None:
                counts[channel.topic] = counts.get(channel.topic, 0) + n
    return counts


def _check_metadata(bag: BagContents) -> None:
    """metadata.yaml's counts against the files' own: a warning naming each difference."""
    info = bag.metadata.get("rosbag2_bagfile_information") if bag.metadata else None
    if not isinstance(info, dict) or bag.state() != "complete":
        return
    counts = message_counts(bag)
    listed = {}
    for entry in info.get("topics_with_message_count") or []:
        try:
            listed[entry["topic_metadata"]["name"]] = int(entry["message_count"])
        except (KeyError, TypeError, ValueError):
            continue
    wrong = [f"{topic}: {n} listed, {counts.get(topic, 0)} in the files"
             for topic, n in listed.items() if n != counts.get(topic, 0)]
    total = info.get("message_count")
    if isinstance(total, int) and total != sum(counts.values()):
        wrong.append(f"total: {total} listed, {sum(counts.values())} in the files")
    if wrong:
        bag.warnings.append(f"{bag.path / 'metadata.yaml'} does not match the files ("
                            + "; ".join(wrong) + "); scripts/bag.sh reindex rewrites it")


def custom_data(path) -> dict:
    """How a bag was made: metadata.yaml's ``custom_data``, else the MCAP metadata record
    ``adaptive_control_lab.provenance`` of its first file (a file alone, or a bag whose
    metadata.yaml is lost); {} when it has neither. Raises BagError when ``custom_data`` is
    there but not a mapping (a bag is data: its shape is checked, never assumed)."""
    from mcap.reader import make_reader

    from .bag_writer import PROVENANCE

    path = Path(path)
    meta = path / "metadata.yaml"
    if path.is_dir() and meta.is_file():
        try:
            info = (yaml.safe_load(meta.read_text()) or {}).get("rosbag2_bagfile_information")
        except yaml.YAMLError:
            info = None
        if isinstance(info, dict) and info.get("custom_data"):
            given = info["custom_data"]
            if not isinstance(given, dict):
                raise BagError(f"{meta}: custom_data is a {type(given).__name__}, not a "
                               "mapping of strings; its provenance is not used")
            return {str(k): str(v) for k, v in given.items()}
    files = sorted(path.glob("*.mcap")) if path.is_dir() else [path]
    for file in files[:1]:
        try:
            with open(file, "rb") as handle:
                for record in make_reader(handle).iter_metadata():
                    if record.name == PROVENANCE:
                        return dict(record.metadata)
        except Exception:  # noqa: BLE001 - a damaged file says nothing; read_bag reports it
            return {}
    return {}
