"""Complete message definitions in rosbag2's ``ros2msg`` form, from the installed .msg files.

The top-level .msg text comes first; each dependency follows after a line of 80 '=' and a line
``MSG: pkg/msg/Type`` (rosbag2 docs/message_definition_encoding.md). No rclpy import.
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
              "int32", "uint32", "int64", "uint64", "string", "wstring"}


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


def _dependencies(text: str, package: str) -> list[str]:
    deps = []
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        field_type = re.split(r"\s+", line)[0]
        if "=" in line.split(None, 1)[-1] and field_type in PRIMITIVES:
            continue  # a constant
        base = re.sub(r"(\[.*\]|<=\d+)$", "", field_type)
        base = re.sub(r"<=\d+", "", base)
        if base in PRIMITIVES:
            continue
        if "/" not in base:
            base = f"{package}/{base}"
        pkg, _, name = _split(base)
        deps.append(f"{pkg}/msg/{name}")
    return deps


@cache
def definition_text(type_name: str) -> str:
    """The complete ros2msg definition of ``type_name`` (e.g. sensor_msgs/msg/JointState)."""
    pkg, _, name = _split(type_name)
    root = f"{pkg}/msg/{name}"
    text = _interface_file(root, ".msg").read_text()
    parts = [text.rstrip("\n")]
    seen, queue = {root}, _dependencies(text, pkg)
    while queue:
        dep = queue.pop(0)
        if dep in seen:
            continue
        seen.add(dep)
        dep_text = _interface_file(dep, ".msg").read_text()
        parts += [SEPARATOR, f"MSG: {dep}", dep_text.rstrip("\n")]
        queue += _dependencies(dep_text, dep.split("/")[0])
    return "\n".join(parts) + "\n"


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
