"""Complete message definitions in rosbag2's ``ros2msg`` form, from the installed .msg files.

Written as rosbag2's LocalMessageDefinitionSource (rosbag2_cpp) writes them, which is what
Foxglove's parser reads: the top-level .msg text as it is in the file; then, for each
dependency in sorted order, depth first and each only once, a newline, a line of 80 '=', a line
``MSG: <type as the field names it>`` (``std_msgs/Header``) and that type's text. No rclpy.
"""

from __future__ import annotations

import json
import os
import re
import sys
from functools import cache
from pathlib import Path

SEPARATOR = "=" * 80
PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
              "int32", "uint32", "int64", "uint64", "string"}  # rosbag2's PRIMITIVE_TYPES


class DefinitionError(LookupError):
    pass


def _share_dirs() -> list[Path]:
    dirs = [Path(p) / "share" for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)
            if p]
    return dirs + [Path(sys.prefix) / "share"]


def _interface_file(type_name: str, suffix: str) -> Path:
    pkg, kind, name = _split(type_name)
    for share in _share_dirs():
        path = share / pkg / kind / f"{name}{suffix}"
        if path.is_file():
            return path
    raise DefinitionError(f"no {name}{suffix} for {type_name} under {_share_dirs()}")


def _split(type_name: str) -> tuple[str, str, str]:
    parts = type_name.split("/")
    if len(parts) == 2:
        return parts[0], "msg", parts[1]
    if len(parts) == 3:
        return parts[0], parts[1], parts[2]
    raise DefinitionError(f"'{type_name}' is not pkg/msg/Type")


# rosbag2's MSG_FIELD_TYPE_REGEX: the first word of a line, with an optional array suffix
FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")


def _dependencies(text: str, package: str) -> list[str]:
    """The types a .msg text uses, as its fields name them (``pkg/Type``), sorted."""
    found = set()
    for match in FIELD_TYPE.finditer(text):
        name = match.group(1)
        if name in PRIMITIVES:
            continue
        found.add(name if "/" in name else f"{package}/{name}")
    return sorted(found)


@cache
def definition_text(type_name: str) -> str:
    """The complete ros2msg definition of ``type_name`` (e.g. sensor_msgs/msg/JointState)."""
    seen: set[str] = set()

    def append(name: str) -> str:
        pkg, _, short = _split(name)
        text = _interface_file(f"{pkg}/msg/{short}", ".msg").read_text()
        result = text
        for dep in _dependencies(text, pkg):
            if dep not in seen:
                seen.add(dep)
                result += f"\n{SEPARATOR}\nMSG: {dep}\n" + append(dep)
        return result

    return append(type_name)


@cache
def type_hash(type_name: str) -> str:
    """RIHS01 type description hash of the installed interface, or '' when unknown."""
    try:
        data = json.loads(_interface_file(type_name, ".json").read_text())
    except (DefinitionError, ValueError):
        return ""
    for entry in data.get("type_hashes", []):
        if entry.get("type_name") == type_name:
            return entry.get("hash_string", "")
    return ""


def has_header(type_name: str) -> bool:
    """Whether the first field is a std_msgs/Header (its stamp is then the publish time)."""
    pkg, _, name = _split(type_name)
    text = _interface_file(f"{pkg}/msg/{name}", ".msg").read_text()
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            return line.split()[0] in ("std_msgs/Header", "Header")
    return False
