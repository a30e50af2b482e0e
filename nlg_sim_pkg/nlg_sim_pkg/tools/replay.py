"""``nlg-replay BAG [BAG ...]``: recorded bags as a Rerun recording with a saved blueprint.

BAG is a rosbag2 directory (``metadata.yaml`` + ``*.mcap``) or one ``.mcap`` file.  Every numeric
field of every topic becomes a time series on the ``sim_time`` timeline (a duration from the
first stamp) and ``log_time``; the blueprint shows the five DOFs, lateral acceleration, speed,
runway excitation, the phase plane of θ against θ̇ (the last few cycles), the peak |θ| and |ÿ|
against speed after a ramp (with the critical speeds of --config marked) and the runway profile
under the wheels.  Several bags (e.g. damper on / off) are overlaid in one recording, one colour
a run.  No ROS runtime is used: messages are decoded from the schemas stored in the bag.

  --save out.rrd   write the recording (with its blueprint) and out.rbl (the blueprint alone)
  --spawn          open the native viewer on it (the viewer reads the file; it opens no port)
  --serve-web      serve the web viewer and the recording on 127.0.0.1 only, until Ctrl-C
  --screenshot PNG what the viewer shows, rendered headless (Xvfb + Mesa software Vulkan)

Any error exits with status 2 and one line on stderr.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn

from mcap.exceptions import McapError

from ..recording.errors import BagError
from ..replay import heap, screenshot
from ..replay.convert import convert

LOCALHOST = "127.0.0.1"


def viewer_binary() -> Path:
    """The native ``rerun`` binary of the pinned rerun-sdk (not the venv's Python wrapper), so
    that ending its pid ends the viewer."""
    import rerun_cli

    path = Path(rerun_cli.__file__).parent / "rerun"
    if not path.is_file():
        raise FileNotFoundError(f"the rerun viewer binary is missing: {path} (reinstall rerun-sdk: make setup)")
    return path


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="nlg-replay", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog="example: nlg-replay bags/example --save /tmp/example.rrd --spawn")
    p.add_argument("bag", type=Path, nargs="+", help="rosbag2 directory (metadata.yaml + *.mcap) or an .mcap "
                   "file; several: overlaid in one recording")
    p.add_argument("--config", type=Path, metavar="FILE", help="parameter file the runs used, for the critical "
                   "speeds marked on the peak-vs-speed view (default: config/baseline.yaml)")
    p.add_argument("--save", type=Path, metavar="OUT.rrd", help="write the recording here (and OUT.rbl)")
    p.add_argument("--blueprint", type=Path, metavar="OUT.rbl", help="where to write the blueprint "
                   "(default: next to the .rrd)")
    p.add_argument("--spawn", action="store_true", help="open the native viewer on the replay")
    p.add_argument("--serve-web", action="store_true", help="serve the web viewer on 127.0.0.1")
    p.add_argument("--web-port", type=int, default=9090, help="web viewer HTTP port (default 9090)")
    p.add_argument("--grpc-port", type=int, default=9876, help="gRPC port of the web viewer's data (default 9876)")
    p.add_argument("--screenshot", type=Path, metavar="PNG", help="render the viewer headless to PNG "
                   "(needs xvfb mesa-vulkan-drivers libgl1-mesa-dri)")
    p.add_argument("--window-size", default="1600x900", help="viewer size for --screenshot (default 1600x900)")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    if not (args.save or args.spawn or args.serve_web or args.screenshot):
        print("nlg-replay: error: say what to do: --save OUT.rrd, --spawn, --serve-web and/or --screenshot PNG",
              file=sys.stderr)
        return 2
    if args.save is not None and args.save.suffix != ".rrd":
        print(f"nlg-replay: error: --save wants a .rrd path, got {args.save}", file=sys.stderr)
        return 2
    rrd = args.save
    if rrd is None:
        stem = "+".join(b.resolve().name.removesuffix(".mcap") for b in args.bag) or "replay"
        rrd = Path(tempfile.mkdtemp(prefix="nlg-replay-")) / f"{stem}.rrd"
    if args.config is not None:  # checked before the bag is read, not after
        from ..core import parameters

        if not args.config.is_file():
            print(f"nlg-replay: error: --config {args.config}: no such parameter file", file=sys.stderr)
            return 2
        try:
            parameters.load(args.config)
        except parameters.ParameterError as exc:
            print(f"nlg-replay: error: --config {exc}", file=sys.stderr)
            return 2
    heap.return_freed_buffers()  # a table let go once sent leaves the resident set (see replay.heap)
    try:
        report = convert(args.bag, rrd, args.blueprint, config=args.config,
                         warn=lambda line: print(f"nlg-replay: warning: {line}", file=sys.stderr))
        if not args.quiet:
            print("\n".join(report.lines()))
        if args.screenshot:
            seconds = screenshot.take(viewer_binary(), report.rrd, report.rbl, args.screenshot, window=args.window_size,
                                      trace_colours=report.trace_colours)
            if not args.quiet:
                print(f"nlg-replay: screenshot {args.screenshot} ({seconds:.1f} s)")
        if args.spawn:
            # the native viewer's own gRPC server binds 0.0.0.0 unless told: loopback, free port
            viewer = subprocess.Popen([str(viewer_binary()), "--bind", LOCALHOST, "--new", str(report.rrd), str(report.rbl)],
                                      start_new_session=True, stdin=subprocess.DEVNULL)
            if not args.quiet:
                print(f"nlg-replay: viewer started (pid {viewer.pid}) on {report.rrd}")
        if args.serve_web:
            cmd = [str(viewer_binary()), "--serve-web", "--bind", LOCALHOST, "--web-viewer-port", str(args.web_port),
                   "--port", str(args.grpc_port), str(report.rrd), str(report.rbl)]
            if not args.quiet:
                print(f"nlg-replay: web viewer on http://{LOCALHOST}:{args.web_port} (Ctrl-C ends it)", flush=True)
            try:
                return subprocess.call(cmd)
            except KeyboardInterrupt:
                return 0
    except (BagError, screenshot.ScreenshotError, OSError, ValueError, McapError) as exc:
        print(f"nlg-replay: error: {exc}", file=sys.stderr)
        return 2
    return 0


def run() -> NoReturn:
    """The ``nlg-replay`` command: ``main``, then the process ends without the interpreter's
    teardown (freeing every module and array, Rerun's exit handlers: ~0.08 s, a tenth of a
    5-minute bag's replay), once stdout and stderr are flushed: by then the recording and its
    blueprint are written and closed (``convert`` disconnects the recording, which writes the
    .rrd's footer).  An exception leaves the normal way (its traceback)."""
    code = main()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


if __name__ == "__main__":
    run()
