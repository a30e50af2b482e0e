"""nlg-bag: look at a bag and repair one a crash left open (no ROS runtime needed).

  nlg-bag info BAG               topics, types, counts, rates, sim-time span, GearState.step gaps,
                                 the recorder's drop counts, size, and whether it is finalised
  nlg-bag recover BAG [--out NEW] rebuild the summary, chunk and message indexes and metadata.yaml
                                 of a bag left by SIGKILL, power loss or a full disk: in place
                                 (a temp file renamed over the original) or to a new path

BAG is a rosbag2 directory (metadata.yaml + *.mcap) or one .mcap file.  Any error exits with
status 2 and one line on stderr.  docs/bags.md has the details.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from ..recording import bag_info, recover
from ..recording.errors import BagError


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="nlg-bag", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog="example: nlg-bag info bags/example; nlg-bag recover bags/demo_x")
    sub = p.add_subparsers(dest="command", required=True, metavar="{info,recover}")
    i = sub.add_parser("info", help="what a bag holds, and whether it is finalised")
    i.add_argument("bag", type=Path, help="rosbag2 directory or .mcap file")
    r = sub.add_parser("recover", help="rebuild the index and metadata.yaml of an unfinalised bag")
    r.add_argument("bag", type=Path, help="rosbag2 directory or .mcap file")
    r.add_argument("--out", type=Path, metavar="NEW", help="write the recovered bag here (a new directory, "
                   "or a new .mcap file for a file) instead of in place")
    return p


def _recover(args: argparse.Namespace) -> list[str]:
    results = recover.recover(args.bag, args.out)
    out = []
    for r in results:
        what = ("was finalised; rebuilt" if r.was_finalised else f"was not finalised ({r.stop})")
        dropped = f", {r.dropped_bytes} unreadable bytes after the last complete record dropped" if r.dropped_bytes else ""
        out.append(f"nlg-bag: {r.source} {what}: {r.messages} messages in {r.chunks} chunks -> {r.target}{dropped}")
    if not args.bag.is_file():
        out.append(f"nlg-bag: metadata.yaml written in {args.out or args.bag}")
    return out


def main(argv: Sequence[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    try:
        text = bag_info.lines(bag_info.info(args.bag)) if args.command == "info" else _recover(args)
    except (BagError, OSError, ValueError) as exc:
        print(f"nlg-bag: error: {exc}", file=sys.stderr)
        return 2
    print("\n".join(text))
    return 0


if __name__ == "__main__":
    sys.exit(main())
