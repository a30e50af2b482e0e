"""nlg-bag: look at a bag and repair one a crash left open (no ROS runtime needed).

  nlg-bag info BAG               topics, types, counts, rates, sim-time span, GearState.step gaps,
                                 the recorder's drop counts, size, and whether it is finalised
  nlg-bag recover BAG [--out NEW] [--force]
                                 rebuild the summary, chunk and message indexes and metadata.yaml
                                 of a bag left by SIGKILL, power loss or a full disk: in place
                                 (a temp file renamed over the original) or to a new path.  A
                                 damaged record (bad CRC, bad body) is left out and counted, every
                                 other chunk kept; a finalised intact file is left as it is.  In
                                 place it refuses a file the scan could not read to its end (other
                                 than a cut-off end) or one modified in the last 5 s: use --out
                                 NEW, or --force

BAG is a rosbag2 directory (metadata.yaml + *.mcap) or one .mcap file.  Any error exits with
status 2 and one line on stderr.  docs/bags.md has the details.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from mcap.exceptions import McapError

from ..recording import bag_info, recover
from ..recording.errors import BagError


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="nlg-bag", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog="example: nlg-bag info bags/example; nlg-bag recover bags/demo_x")
    sub = p.add_subparsers(dest="command", required=True, metavar="{info,recover}")
    i = sub.add_parser("info", help="what a bag holds, and whether it is finalised")
    i.add_argument("bag", type=Path, help="rosbag2 directory or .mcap file")
    r = sub.add_parser("recover", help="rebuild the index and metadata.yaml of an unfinalised or damaged bag")
    r.add_argument("bag", type=Path, help="rosbag2 directory or .mcap file")
    r.add_argument("--out", type=Path, metavar="NEW", help="write the recovered bag here (a new directory, "
                   "or a new .mcap file for a file) instead of in place")
    r.add_argument("--force", action="store_true", help="replace in place even when the scan stopped at "
                   "bytes it cannot read before the end, or the file was modified in the last 5 s")
    return p


def _recover(args: argparse.Namespace) -> list[str]:
    results = recover.recover(args.bag, args.out, force=args.force)
    out = []
    for r in results:
        if r.left_as_is:
            out.append(f"nlg-bag: {r.source} is finalised and intact: left as it is ({r.messages} messages "
                       f"in {r.chunks} chunks)")
            continue
        what = ("was finalised; rebuilt" if r.was_finalised else f"was not finalised ({r.stop})")
        dropped = f", {r.dropped_bytes} unreadable bytes after the last complete record dropped" if r.dropped_bytes else ""
        dropped += f", {r.damage}" if r.damage else ""
        dropped += f", {r.skipped} application records (opcode 0x80-0xff) not copied" if r.skipped else ""
        if r.undefined:
            dropped += (f", {sum(r.undefined.values())} messages on channels whose definition was lost "
                        f"(ids {', '.join(map(str, sorted(r.undefined)))}; kept under {recover.LOST_TOPIC}ID)")
        out.append(f"nlg-bag: {r.source} {what}: {r.messages} messages in {r.chunks} chunks -> {r.target}{dropped}")
    if any(r.metadata_written for r in results):
        out.append(f"nlg-bag: metadata.yaml written in {args.out or args.bag}")
    return out


def main(argv: Sequence[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    try:
        text = bag_info.lines(bag_info.info(args.bag)) if args.command == "info" else _recover(args)
    except (BagError, OSError, ValueError, McapError) as exc:
        print(f"nlg-bag: error: {str(exc) or type(exc).__name__}", file=sys.stderr)
        return 2
    try:
        print("\n".join(text))
        sys.stdout.flush()
    except BrokenPipeError:  # `nlg-bag info BAG | head`: the reader has what it wanted
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # no second error when Python flushes stdout at exit
    return 0


if __name__ == "__main__":
    sys.exit(main())
