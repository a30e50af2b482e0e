"""The byte layout of a fixed-layout ROS 2 message in CDR, as a numpy structured dtype: decode a
whole topic at once instead of one message at a time (ROS-free, from the bag's schema text).

A type is *fixed-layout* when it has no sequences (``T[]``, ``T[<=N]``) and no wide strings:
primitives, nested types, fixed arrays ``T[N]`` and strings.  A string's length moves every field
after it, so the layout is computed from one sample message (reading each string's length from
its bytes), and holds for every message of the topic whose string lengths (and
4-byte encapsulation header) are the sample's and whose length is the sample's: in a bag that is
every message of a topic whose ``frame_id`` keeps its length.  :meth:`Layout.matches` says which rows do.

CDR (plain, XCDR1, as rmw_fastrtps writes ROS 2 messages): a 4-byte encapsulation header
(``00 01`` = little endian), then the fields in order, each primitive aligned to its size (at
most 8) counted from after that header; a string is a uint32 length (including its NUL) and
the bytes; ``bool``, ``byte``, ``char``, ``uint8``, ``int8`` are one byte.  Only little endian
is laid out (big-endian data goes the generic way).

Columns are named as the replay names them (``header.stamp``, ``a.b``, ``arr[2]``); a
``builtin_interfaces/Time`` or ``Duration`` is one column in seconds (``sec + nanosec * 1e-9``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

PRIMITIVES = {"bool": "u1", "byte": "u1", "char": "u1", "int8": "i1", "uint8": "u1", "int16": "<i2",
              "uint16": "<u2", "int32": "<i4", "uint32": "<u4", "int64": "<i8", "uint64": "<u8",
              "float32": "<f4", "float64": "<f8"}
TIME_TYPES = ("builtin_interfaces/msg/Time", "builtin_interfaces/msg/Duration")
ENCAPSULATION = 4
LITTLE_ENDIAN = b"\x00\x01"


class NotFixed(ValueError):
    """The type (or this sample) has no fixed layout; the text says why."""


@dataclass
class Layout:
    """Where each numeric field of a type is, for messages of exactly ``size`` bytes."""

    type_name: str
    size: int
    dtype: np.dtype
    # column path -> its dtype fields (two for a time: sec, nanosec), each (name, element index
    # into a primitive array field or None)
    columns: list[tuple[str, list[tuple[str, int | None]]]]
    fixed_regions: list[tuple[int, int]]  # byte ranges that must equal the sample's (header, string lengths)
    sample: bytes
    strings: list[str] = field(default_factory=list)  # string field paths (not numeric)
    stamp: tuple[str, str] | None = None  # dtype fields of a top-level header.stamp

    def matches(self, rows: np.ndarray) -> np.ndarray:
        """Which rows (uint8, shape (n, size)) are laid out as the sample."""
        rows = np.ascontiguousarray(rows)
        ok = np.ones(rows.shape[0], dtype=bool)
        sample = np.frombuffer(self.sample, dtype=np.uint8)
        for a, b in self.fixed_regions:
            if b - a == 4:  # the encapsulation header, a string's length: one uint32 compare a row
                got = np.ndarray((rows.shape[0],), "<u4", buffer=rows, offset=a, strides=(rows.shape[1],))
                ok &= got == int.from_bytes(self.sample[a:b], "little")
            else:
                ok &= np.all(rows[:, a:b] == sample[a:b], axis=1)
        return ok

    @property
    def paths(self) -> list[str]:
        """The column paths, in the order of :meth:`decode_fields`' rows."""
        return [path for path, _ in self.columns]

    def decode_fields(self, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """Rows that match as one float64 array (len(columns), n), row j = field ``paths[j]``
        (fields-major: each field is written contiguously, 4x faster than into a row-major
        table's columns), and header.stamp in int64 ns (or None).  No per-message Python."""
        rec = np.ascontiguousarray(rows).view(self.dtype).reshape(-1)
        out = np.empty((len(self.columns), rec.size), dtype=np.float64)
        for j, (_, refs) in enumerate(self.columns):
            name, index = refs[0]
            out[j] = rec[name] if index is None else rec[name][:, index]
            if len(refs) == 2:  # a Time/Duration: sec + nanosec * 1e-9
                out[j] += rec[refs[1][0]] * 1e-9
        stamp = None
        if self.stamp is not None:
            stamp = rec[self.stamp[0]].astype(np.int64) * 1_000_000_000 + rec[self.stamp[1]].astype(np.int64)
        return out, stamp

    def decode(self, rows: np.ndarray) -> tuple[dict[str, np.ndarray], np.ndarray | None]:
        """float64 columns (by path) of rows that match, and header.stamp in int64 ns (or None)."""
        fields, stamp = self.decode_fields(rows)
        return dict(zip(self.paths, fields)), stamp


def parse_types(schema_text: str, type_name: str) -> dict:
    """The field definitions of a ``ros2msg`` schema (rosbags' parser); NotFixed if it does not parse."""
    from rosbags.typesys import get_types_from_msg

    try:
        return get_types_from_msg(schema_text, type_name)
    except Exception as exc:  # rosbags raises its own error types for every bad text
        raise NotFixed(f"schema of {type_name} does not parse ({type(exc).__name__}: {exc})") from None


def normalise(type_name: str) -> str:
    """``pkg/Type`` -> ``pkg/msg/Type`` (rosbags' names)."""
    parts = type_name.split("/")
    return f"{parts[0]}/msg/{parts[1]}" if len(parts) == 2 else type_name


class _Builder:
    def __init__(self, types: dict, sample: bytes) -> None:
        self.types, self.sample = types, sample
        self.names: list[str] = []
        self.formats: list[str] = []
        self.offsets: list[int] = []
        self.columns: list[tuple[str, list[tuple[str, int | None]]]] = []
        self.regions: list[tuple[int, int]] = [(0, ENCAPSULATION)]
        self.strings: list[str] = []
        self.pos = 0  # after the encapsulation header

    def _align(self, size: int) -> None:
        self.pos += (-self.pos) % min(size, 8)

    def _primitive(self, kind: str, count: int | None = None) -> tuple[str, int | None]:
        """A primitive field (or a fixed array of ``count``: one numpy sub-array field)."""
        code = PRIMITIVES[kind]
        size = np.dtype(code).itemsize
        self._align(size)
        n = 1 if count is None else count
        # before laying out anything: a schema may claim an array far larger than the sample
        if ENCAPSULATION + self.pos + n * size > len(self.sample):
            raise NotFixed(f"sample of {len(self.sample)} bytes is shorter than its layout "
                           f"({kind}[{n}] at byte {ENCAPSULATION + self.pos})")
        name = f"f{len(self.names)}"
        self.names.append(name)
        self.formats.append(code if count is None else (code, (count,)))
        self.offsets.append(ENCAPSULATION + self.pos)
        self.pos += n * size
        return name, None

    def _string(self, path: str) -> None:
        self._align(4)
        at = ENCAPSULATION + self.pos
        if at + 4 > len(self.sample):
            raise NotFixed("sample shorter than its layout")
        n = int.from_bytes(self.sample[at:at + 4], "little")
        self.regions.append((at, at + 4))  # its length moves what follows; its text does not
        self.strings.append(path)
        self.pos += 4 + n

    def element(self, path: str, node: tuple) -> None:
        from rosbags.interfaces import Nodetype

        kind, desc = node
        if kind == Nodetype.BASE:
            base = desc[0]
            if base == "string":
                self._string(path)
            elif base in PRIMITIVES:
                self.columns.append((path, [self._primitive(base)]))
            else:
                raise NotFixed(f"{path}: {base} is not laid out")
        elif kind == Nodetype.NAME:
            name = normalise(desc)
            if name in TIME_TYPES:
                self.columns.append((path, [self._primitive("int32"),
                                            self._primitive("uint32")]))
            else:
                self.message(name, path)
        elif kind == Nodetype.ARRAY:
            inner, count = desc
            if inner[0] == Nodetype.BASE and inner[1][0] in PRIMITIVES:
                name, _ = self._primitive(inner[1][0], count)
                self.columns.extend((f"{path}[{i}]", [(name, i)]) for i in range(count))
                return
            for i in range(count):  # each element takes at least a byte: the sample's length bounds this
                if ENCAPSULATION + self.pos > len(self.sample):
                    raise NotFixed(f"sample of {len(self.sample)} bytes is shorter than its layout ({path})")
                self.element(f"{path}[{i}]", inner)
        else:
            raise NotFixed(f"{path} is a sequence (variable length)")

    def message(self, type_name: str, prefix: str) -> None:
        if type_name not in self.types:
            raise NotFixed(f"{type_name} is not defined in the schema")
        fields = self.types[type_name][1]
        if not fields:
            raise NotFixed(f"{type_name} has no fields")
        for name, node in fields:
            self.element(f"{prefix}.{name}" if prefix else name, node)


def layout(schema_text: str, type_name: str, sample: bytes) -> Layout:
    """The layout of ``type_name`` for messages laid out as ``sample``; NotFixed why not."""
    if sample[:2] != LITTLE_ENDIAN:
        raise NotFixed("not little-endian CDR")
    root = normalise(type_name)
    b = _Builder(parse_types(schema_text, root), sample)
    b.message(root, "")
    size = ENCAPSULATION + b.pos
    # CDR pads the end to nothing; the serialised length is the end of the last field (rmw may pad
    # the end to 4: accept a sample up to 3 bytes longer)
    if not (size <= len(sample) <= size + 3) or not b.names:
        raise NotFixed(f"sample of {len(sample)} bytes, the layout has {size}")
    dtype = np.dtype({"names": b.names, "formats": b.formats, "offsets": b.offsets, "itemsize": len(sample)})
    stamp = next((refs for path, refs in b.columns if path == "header.stamp" and len(refs) == 2), None)
    return Layout(root, len(sample), dtype, b.columns, b.regions, bytes(sample), b.strings,
                  (stamp[0][0], stamp[1][0]) if stamp else None)
