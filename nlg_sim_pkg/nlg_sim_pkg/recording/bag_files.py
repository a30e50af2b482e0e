"""The ``.mcap`` files of a bag: a rosbag2 directory (``metadata.yaml`` + ``*.mcap``) or one file."""

from __future__ import annotations

from pathlib import Path

import yaml

from .errors import BagError


def mcap_files(bag: Path, use_metadata: bool = True) -> list[Path]:
    """The ``.mcap`` files of ``bag`` in recording order: those metadata.yaml lists (when
    ``use_metadata`` and it lists any), else every ``*.mcap`` of the directory, sorted."""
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
    files = sorted(bag.glob("*.mcap"))
    if not files:
        raise BagError(f"{bag}: no .mcap file in this directory")
    return files
