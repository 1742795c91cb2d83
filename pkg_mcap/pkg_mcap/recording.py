"""What the recorder checks and reads, without ROS: its parameters, the publication sequence
numbers of each topic, the log time of each message, a message type's class by name, the
run's provenance file, and the mount point that a full disk is named by. No rclpy: the take
loop is handed the subscription."""

from __future__ import annotations

import errno
import importlib
import json
import os
from pathlib import Path

from pkg_common.names import CLOCK
from pkg_common.validation import ParameterError

from .cdr import CdrError, stamp_ns


def check_parameters(v: dict, drain_period_max: float, depth: int) -> None:
    """The recorder's parameter values, each refused by name when out of range."""
    for name in ("flush_period", "discovery_period", "drain_period"):
        if v[name] <= 0:
            raise ParameterError(name, v[name], "must be > 0 s")
    if v["drain_period"] > drain_period_max:
        raise ParameterError("drain_period", v["drain_period"],
                             f"must be <= {drain_period_max} s (the readers hold {depth} "
                             "messages a topic between drains)")
    if isinstance(v["max_publishers"], bool) or not 0 <= v["max_publishers"] <= 1000:
        raise ParameterError("max_publishers", v["max_publishers"],
                             "an integer in 0..1000 (0 = any number)")
    if isinstance(v["max_bag_size"], bool) or v["max_bag_size"] < 0:
        raise ParameterError("max_bag_size", v["max_bag_size"], "bytes >= 0 (0 = no split)")
    if not v["max_bag_duration"] >= 0:
        raise ParameterError("max_bag_duration", v["max_bag_duration"],
                             "seconds >= 0 (0 = no split)")
    if v["compression"] not in ("zstd", "lz4", "none"):
        raise ParameterError("compression", v["compression"], "one of zstd, lz4, none")


class LogTimes:
    """(log_time, publish_time) of each message: publish_time its header stamp; log_time when
    the middleware received it, or with ``sim_clock`` its own stamp (for a message without
    one, the newest stamp recorded before it), so that a lockstep run's bag is on simulated
    time without a second /clock subscription for a time source."""

    def __init__(self, sim_clock: bool):
        self.sim_clock = sim_clock
        self.sim_ns = 0  # sim_clock: the newest stamp recorded so far
        self.headers: dict[str, bool] = {}  # topic -> its type has a std_msgs/Header

    def of(self, topic: str, data: bytes, received_ns: int) -> tuple[int, int | None]:
        stamp = None
        if self.headers.get(topic) or topic == CLOCK:
            try:
                stamp = stamp_ns(data)
            except CdrError:
                pass
        if self.sim_clock:  # the message's own stamp: a replay then sends one per period
            if stamp is not None and stamp > self.sim_ns:
                self.sim_ns = stamp
            log_time = stamp if stamp is not None else self.sim_ns
        else:
            log_time = received_ns
        return log_time, (stamp if topic != CLOCK else None)


def take_all(sub, check: SequenceCheck, write) -> int:
    """Take every message waiting on the raw subscription ``sub``, each seen by ``check`` and
    handed to ``write(data, received_ns)``; how many were taken."""
    taken = 0
    while True:
        try:
            with sub.handle:
                result = sub.handle.take_message(sub.msg_type, sub.raw)
        except Exception:  # noqa: BLE001 (a destroyed handle at shutdown)
            return taken
        if result is None or result[0] is None:
            return taken
        info = result[1]
        number = info.get("publication_sequence_number")
        if number is not None:  # None: an rmw that does not number them
            check.see(number)
        write(result[0], info["received_timestamp"])
        taken += 1


class SequenceCheck:
    """The publication sequence numbers of one topic's messages as they are taken. A number
    skipped is a message the bag lacks, whatever lost it: the middleware (which may also
    report it lost), or a reader history that overflowed (which reports nothing). Numbers are
    per publisher and the middleware does not say whose a message is, so a topic whose numbers
    ever go back (a second publisher, or one restarted) is not checked."""

    __slots__ = ("last", "skipped", "several")

    def __init__(self):
        self.last = None  # the last number taken
        self.skipped = 0  # numbers never taken between the first and the last
        self.several = False  # the numbers went back: more than one publisher

    def see(self, number: int) -> None:
        last = self.last
        if last is not None:
            if number > last + 1:
                self.skipped += number - last - 1
            elif number <= last:
                self.several = True
        self.last = number

    @property
    def missing(self) -> int:
        return 0 if self.several else self.skipped


def message_class(type_name: str):
    pkg, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


def read_provenance(path: str) -> dict:
    """``provenance_file``: a JSON object of strings (run_experiment writes it), for the
    bag's custom_data; '' for none. Raises ParameterError naming what is wrong."""
    if not path:
        return {}
    try:
        document = json.loads(Path(path).read_text())
    except OSError as err:
        raise ParameterError("provenance_file", path, err.strerror or str(err)) from None
    except ValueError as err:
        raise ParameterError("provenance_file", path, f"not JSON ({err})") from None
    if not isinstance(document, dict):
        raise ParameterError("provenance_file", path, "must hold one JSON object")
    return {str(k): v if isinstance(v, str) else json.dumps(v) for k, v in document.items()}


def mount_point(path: Path) -> str:
    """The mount point of the filesystem that holds ``path`` (the DEVICE a user knows)."""
    path = Path(os.path.abspath(path))
    while not os.path.ismount(path) and path != path.parent:
        path = path.parent
    return str(path)


def cannot_write_line(err: OSError, folder: Path, taken: int, durable: int) -> str:
    """The one line a recorder that can no longer write says."""
    what = "no space left" if err.errno == errno.ENOSPC else (err.strerror or str(err))
    return (f"recorder: {what} on {mount_point(folder)} after {taken} messages; the bag holds "
            f"those that reached the disk, at least the {durable} flushed before it "
            f"(scripts/bag.sh info {folder})")
