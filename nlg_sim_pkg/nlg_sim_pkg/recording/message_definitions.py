"""``ros2msg`` schema text of a message type with its dependencies, as rosbag2 writes it.

rosbag2 (``rosbag2_cpp/message_definitions/local_message_definition_source.cpp``, Jazzy) stores,
as the MCAP schema of a topic, the text of ``<share>/<pkg>/msg/<Type>.msg`` followed by each
dependency, depth first, in sorted order of the dependency names, each once::

    <text of the root .msg, verbatim>
    ================================================================================
    MSG: std_msgs/Header
    <text of std_msgs/msg/Header.msg, verbatim>
    ================================================================================
    MSG: builtin_interfaces/Time
    <text of Time.msg>

Details copied from that implementation, so the bytes match what ``ros2 bag record`` writes:

* dependencies are the field types found by the regex ``(?:^|\\n)\\s*([a-zA-Z0-9_/]+)(?:\\[[^\\]]*\\])?\\s+``
  that are not primitive; a type without a package (``KeyValue``) is in the package of the file;
* the name after ``MSG:`` is the type as written in the field (``std_msgs/Header``, not
  ``std_msgs/msg/Header``); each definition is joined with ``"\\n"`` + 80 ``=`` + ``"\\nMSG: <name>\\n"``;
* a dependency seen once is not repeated (the root itself is not in that set).

The ``.msg`` files come from the share directory of each package, found from
``AMENT_PREFIX_PATH`` (a sourced ROS 2 install or colcon workspace), the prefix the package's
Python module is installed in, and ``sys.prefix`` (the venv).  The RIHS01 type hash (rosbag2's
``type_description_hash``) is read from the ``.json`` type description rosidl installs next to it.
"""

from __future__ import annotations

import importlib
import json
import os
import re
import sys
from pathlib import Path

SEPARATOR = "=" * 80 + "\n"
_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
PRIMITIVE_TYPES = frozenset({
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
    "uint32", "int64", "uint64", "string"})
_NAME = r"[a-zA-Z][a-zA-Z0-9_]*"
_TYPE_NAME = re.compile(rf"^({_NAME})/(?:({_NAME})/)?({_NAME})$")
MAX_DEPTH = 50  # rosbag2's ROSBAG2_CPP_LOCAL_MESSAGE_DEFINITION_SOURCE_MAX_RECURSION_DEPTH


class UnknownMessageType(LookupError):
    """A type (or one of its dependencies) has no installed definition; the text says which."""


def split_type(type_name: str) -> tuple[str, str, str]:
    """``pkg/msg/Type`` or ``pkg/Type`` -> (pkg, interface kind, Type)."""
    match = _TYPE_NAME.match(type_name)
    if match is None:
        raise UnknownMessageType(f"{type_name!r} is not a message type name (expected pkg/msg/Type)")
    package, kind, name = match.groups()
    return package, kind or "msg", name


def dependencies(text: str, package: str) -> set[str]:
    """Non-primitive field types of a .msg text, as rosbag2 parses them."""
    found = set()
    for match in _FIELD_TYPE.finditer(text):
        field_type = match.group(1)
        if field_type in PRIMITIVE_TYPES:
            continue
        found.add(field_type if "/" in field_type else f"{package}/{field_type}")
    return found


def share_prefixes(package: str) -> list[Path]:
    """Install prefixes that may hold ``share/<package>``, most specific first."""
    prefixes = [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    try:
        module = importlib.import_module(package)
    except ImportError:
        module = None
    module_file = getattr(module, "__file__", None) or next(iter(getattr(module, "__path__", [])), None)
    if module_file:
        # <prefix>/lib/pythonX.Y/site-packages/<package>/__init__.py -> <prefix>
        path = Path(module_file).resolve()
        for parent in path.parents:
            if parent.name == "lib" or parent.name == "lib64":
                prefixes.append(parent.parent)
                break
    prefixes.append(Path(sys.prefix))
    unique: list[Path] = []
    for prefix in prefixes:
        if prefix not in unique:
            unique.append(prefix)
    return unique


def definition_file(type_name: str, extension: str = ".msg") -> Path:
    """The installed ``<share>/<pkg>/msg/<Type><extension>`` of a type, or UnknownMessageType."""
    package, kind, name = split_type(type_name)
    searched = []
    for prefix in share_prefixes(package):
        candidate = prefix / "share" / package / kind / (name + extension)
        if candidate.is_file():
            return candidate
        searched.append(str(candidate))
    raise UnknownMessageType(
        f"no definition of {type_name} installed (looked for {', '.join(searched)}); "
        f"install or source the package {package}")


class DefinitionSource:
    """Full ``ros2msg`` texts, with the .msg files read once (as rosbag2 caches them)."""

    def __init__(self) -> None:
        self._texts: dict[str, tuple[str, set[str]]] = {}

    def _load(self, type_name: str) -> tuple[str, set[str]]:
        if type_name not in self._texts:
            package = split_type(type_name)[0]
            text = definition_file(type_name).read_text(encoding="utf-8")
            self._texts[type_name] = (text, dependencies(text, package))
        return self._texts[type_name]

    def full_text(self, root_type: str) -> str:
        """The schema text rosbag2 stores for ``root_type`` (encoding ``ros2msg``)."""
        seen: set[str] = set()

        def append(type_name: str, depth: int) -> str:
            if depth <= 0:
                raise UnknownMessageType(f"reached the maximum depth resolving the definition of {root_type}")
            try:
                text, deps = self._load(type_name)
            except UnknownMessageType as exc:
                if type_name == root_type:
                    raise
                raise UnknownMessageType(f"{root_type} depends on {type_name}: {exc}") from None
            result = text
            for dep in sorted(deps):
                if dep not in seen:
                    seen.add(dep)
                    result += "\n" + SEPARATOR + f"MSG: {dep}\n" + append(dep, depth - 1)
            return result

        return append(root_type, MAX_DEPTH)


def type_hash(type_name: str) -> str:
    """RIHS01 hash of a type from its installed ``.json`` type description ('' if none)."""
    package, kind, name = split_type(type_name)
    full_name = f"{package}/{kind}/{name}"
    try:
        description = json.loads(definition_file(type_name, ".json").read_text(encoding="utf-8"))
    except (UnknownMessageType, OSError, ValueError):
        return ""
    for entry in description.get("type_hashes", []):
        if entry.get("type_name") == full_name:
            return str(entry.get("hash_string", ""))
    return ""
