"""``ros2msg`` schema text of a message type, with its dependencies concatenated as rosbag2 does.

The top-level definition comes first; every dependency follows a line of 80 ``=`` and a line
``MSG: pkg/msg/Name`` (rosbag2 ``docs/message_definition_encoding.md``).  The ``.msg`` files are
found under ``<prefix>/share/<pkg>/msg/`` of every prefix on ``AMENT_PREFIX_PATH`` and of
``sys.prefix`` (the venv, where set-up installs ``nlg_msgs``).
"""

from __future__ import annotations

import os
import re
import sys
from pathlib import Path

PRIMITIVES = {
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
    "uint32", "int64", "uint64", "string", "wstring",
}
SEPARATOR = "=" * 80


def _prefixes() -> list[Path]:
    prefixes = [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    prefixes.append(Path(sys.prefix))
    return prefixes


def msg_file(type_name: str) -> Path:
    """``pkg/msg/Name`` or ``pkg/Name`` -> the ``.msg`` file that defines it."""
    pkg, name = _split(type_name)
    for prefix in _prefixes():
        path = prefix / "share" / pkg / "msg" / f"{name}.msg"
        if path.is_file():
            return path
    raise FileNotFoundError(f"no {pkg}/msg/{name}.msg under share/ of {[str(p) for p in _prefixes()]}")


def _split(type_name: str) -> tuple[str, str]:
    parts = type_name.split("/")
    if len(parts) == 3 and parts[1] == "msg":
        return parts[0], parts[2]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise ValueError(f"not a message type name: {type_name!r} (want pkg/msg/Name)")


def _dependencies(text: str, package: str) -> list[str]:
    deps = []
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        field_type = re.split(r"\s+", line)[0]
        base = re.sub(r"\[.*\]$", "", field_type)
        base = re.sub(r"<=\d+$", "", base)  # bounded strings: string<=8
        if base in PRIMITIVES:  # constants (``byte OK=0``) are always primitives
            continue
        if base == "Header":
            base = "std_msgs/Header"
        deps.append(base if "/" in base else f"{package}/{base}")
    return deps


def schema_text(type_name: str) -> str:
    """The complete ``ros2msg`` definition of ``type_name`` (e.g. ``nlg_msgs/msg/GearState``)."""
    pkg, name = _split(type_name)
    main = msg_file(type_name).read_text()
    parts = [main.rstrip("\n")]
    seen = {f"{pkg}/{name}"}
    queue = _dependencies(main, pkg)
    while queue:
        dep = queue.pop(0)
        dpkg, dname = _split(dep)
        if f"{dpkg}/{dname}" in seen:
            continue
        seen.add(f"{dpkg}/{dname}")
        text = msg_file(dep).read_text()
        parts.append(f"{SEPARATOR}\nMSG: {dpkg}/msg/{dname}\n{text.rstrip(chr(10))}")
        queue.extend(_dependencies(text, dpkg))
    return "\n".join(parts) + "\n"
