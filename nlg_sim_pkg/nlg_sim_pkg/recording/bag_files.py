"""The ``.mcap`` files of a bag: a rosbag2 directory (``metadata.yaml`` + ``*.mcap``) or one file."""

from __future__ import annotations

import re
from pathlib import Path

import yaml

from .errors import BagError


def mcap_files(bag: Path, use_metadata: bool = True) -> list[Path]:
    """The ``.mcap`` files of ``bag`` in recording order: those metadata.yaml lists (when
    ``use_metadata`` and it lists any), else every ``*.mcap`` of the directory in split order
    (``bag_2`` before ``bag_10``: :func:`split_order`)."""
    bag = Path(bag)
    if bag.is_file():
        if bag.suffix != ".mcap":
            raise BagError(f"{bag}: not an .mcap file (give a bag directory or an .mcap file)")
        return [bag]
    if not bag.is_dir():
        raise BagError(f"{bag}: no such bag (give a bag directory with metadata.yaml or an .mcap file)")
    meta = bag / "metadata.yaml"
    if use_metadata and meta.is_file():
        try:
            info = yaml.safe_load(meta.read_text())["rosbag2_bagfile_information"]
        except (yaml.YAMLError, KeyError, TypeError) as exc:
            raise BagError(f"{meta}: not a rosbag2 metadata.yaml ({exc})") from exc
        if info.get("storage_identifier", "mcap") != "mcap":
            raise BagError(f"{meta}: storage {info.get('storage_identifier')!r}, only mcap bags replay")
        files = [bag / p for p in info.get("relative_file_paths") or []]
        missing = [str(p) for p in files if not p.is_file()]
        if missing:
            raise BagError(f"{meta} lists files that are missing: {', '.join(missing)}")
        if files:
            return files
    files = sorted(bag.glob("*.mcap"), key=split_order)
    if not files:
        raise BagError(f"{bag}: no .mcap file in this directory")
    return files


def split_order(path: Path) -> tuple:
    """Sort key of a split bag's files: the numbers in the name compared as numbers (rosbag2
    names the splits ``NAME_0.mcap``, ``NAME_1.mcap``, ... ``NAME_10.mcap``)."""
    return tuple((0, int(part), "") if part.isdigit() else (1, 0, part)
                 for part in re.split(r"(\d+)", path.name) if part)
