"""A PNG of what the viewer shows for a replay, without a display: the real Rerun viewer under
Xvfb with Mesa's software Vulkan (llvmpipe), ``rerun --screenshot-to shot.png file.rrd file.rbl``.

Needs the Debian packages ``xvfb mesa-vulkan-drivers libgl1-mesa-dri``: ``ensure_packages``
installs them with apt-get when they are missing and we are root (the test suite's set-up does),
else says which command to run.  ``--renderer gl`` fails on this path; software Vulkan works.
A shot takes 15-55 s on 2 cores.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from collections.abc import Sequence
from pathlib import Path

PACKAGES = ("xvfb", "mesa-vulkan-drivers", "libgl1-mesa-dri", "xauth")
# The X screen is far larger than the window so that the pointer (at the screen's centre) is
# outside the window: no hover tooltip in the shot.
SCREEN = "6800x4000x24"


class ScreenshotError(RuntimeError):
    """The headless viewer could not produce a screenshot; the message says why and what to do."""


def missing_packages() -> list[str]:
    missing = []
    if shutil.which("Xvfb") is None:
        missing.append("xvfb")
    if not list(Path("/usr/share/vulkan/icd.d").glob("lvp_icd*.json")):
        missing.append("mesa-vulkan-drivers")
    if not list(Path("/usr/lib").glob("*/dri/swrast_dri.so")) and not Path("/usr/lib/dri/swrast_dri.so").exists():
        missing.append("libgl1-mesa-dri")
    return missing


def ensure_packages(install: bool) -> None:
    """Install the headless-viewer packages with apt-get when missing (``install`` and root)."""
    missing = missing_packages()
    if not missing:
        return
    command = "apt-get update && apt-get install -y " + " ".join(PACKAGES)
    if not install or os.geteuid() != 0 or shutil.which("apt-get") is None:
        raise ScreenshotError(f"the headless viewer needs {', '.join(missing)}: run `{command}` as root")
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    for cmd in (["apt-get", "update", "-qq"], ["apt-get", "install", "-y", "-qq", *PACKAGES]):
        proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=900)
        if proc.returncode != 0:
            raise ScreenshotError(f"`{' '.join(cmd)}` failed ({proc.returncode}): {proc.stderr.strip()[-500:]}")
    still = missing_packages()
    if still:
        raise ScreenshotError(f"still missing after apt-get install: {', '.join(still)}")


def _start_xvfb() -> tuple[subprocess.Popen, str]:
    read_fd, write_fd = os.pipe()
    proc = subprocess.Popen(["Xvfb", "-displayfd", str(write_fd), "-screen", "0", SCREEN, "-nolisten", "tcp"],
                            pass_fds=(write_fd,), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    os.close(write_fd)
    with os.fdopen(read_fd) as pipe:
        display = pipe.readline().strip()
    if not display:
        proc.kill()
        raise ScreenshotError(f"Xvfb did not start: {proc.stderr.read().decode(errors='replace')[-500:] if proc.stderr else ''}")
    return proc, f":{display}"


#: a shot that shows data has coloured pixels (the traces; Rerun's own UI is grey but for a few icons)
COLOURED_CHROMA = 60  # max - min of a pixel's RGB above which it is coloured
RETRY_MARGIN = 1.2  # a shot without data is taken again if the time left is this many times the last shot's
DATA_FRACTION = 0.005  # of a shot's pixels coloured: data is drawn (a good shot of a replay: 4 %)
#: of a shot's pixels in one trace colour (within TRACE_TOLERANCE per channel): that trace is drawn.
#: A good shot of a replay has 0.2-0.8 % of each DOF series' colour; the viewer's dataset page
#: (shown before it has switched to the recording) 0.6 % coloured pixels but none of those, and a
#: shot with the static views drawn but not yet the time series (the peak-vs-speed curves, in the
#: runs' colours when runs are overlaid) 0.04-0.06 % of a run's colour.
TRACE_FRACTION = 1e-3
TRACE_TOLERANCE = 12


def shows_data(png: Path, trace_colours: Sequence[tuple[int, int, int]] = ()) -> bool:
    """Whether the shot shows the recording: each of trace_colours (the series the caller knows are
    drawn) on TRACE_FRACTION of its pixels; without trace_colours, coloured pixels at all (not only
    the viewer's grey frame)."""
    import numpy as np
    from PIL import Image

    rgb = np.asarray(Image.open(png).convert("RGB")).astype(np.int16)
    if trace_colours:
        return all(float(np.mean(np.all(np.abs(rgb - np.array(c)) <= TRACE_TOLERANCE, axis=-1))) >= TRACE_FRACTION
                   for c in trace_colours)
    return float(np.mean(rgb.max(axis=-1) - rgb.min(axis=-1) > COLOURED_CHROMA)) > DATA_FRACTION


def take(viewer: Path, rrd: Path, rbl: Path, png: Path, *, window: str = "1600x900", timeout: float = 200.0,
         trace_colours: Sequence[tuple[int, int, int]] = ()) -> float:
    """Run ``viewer --screenshot-to png rrd rbl`` under a private Xvfb; returns the seconds taken.

    Rerun's screenshotter shoots ten frames after start-up, whatever the viewer has loaded by then;
    on a loaded machine that was before the recordings were in (the panels empty), or before the
    viewer had switched from its dataset page to the recording. A shot that does not show the
    recording (shows_data with the caller's trace_colours) is taken again while the timeout leaves
    time for one more as long as the last (RETRY_MARGIN times): beside two CPU burners a shot took
    50-60 s; a first shot kept because the former 130-s timeout left too little was the dataset
    page, which the former check (coloured pixels at all) passed."""
    import time

    start = time.perf_counter()
    shots = 0
    while True:
        shot_start = time.perf_counter()
        _shoot(viewer, rrd, rbl, png, window, timeout - (shot_start - start))
        shots += 1
        now = time.perf_counter()
        if shows_data(png, trace_colours):
            return now - start
        if timeout - (now - start) < RETRY_MARGIN * (now - shot_start):
            raise ScreenshotError(f"{png} does not show the recording: the viewer had not drawn it in {shots} "
                                  f"shot(s) within {now - start:.0f} s (the last shot is left there)")


def _shoot(viewer: Path, rrd: Path, rbl: Path, png: Path, window: str, timeout: float) -> None:
    """One shot."""
    missing = missing_packages()
    if missing:
        raise ScreenshotError(f"the headless viewer needs {', '.join(missing)}: "
                              f"apt-get install -y {' '.join(PACKAGES)}")
    png = Path(png)
    png.parent.mkdir(parents=True, exist_ok=True)
    if png.exists():
        png.unlink()
    xvfb, display = _start_xvfb()
    try:
        with tempfile.TemporaryDirectory(prefix="nlg-replay-shot-") as home:
            env = dict(os.environ, DISPLAY=display, XDG_RUNTIME_DIR=home,
                       WGPU_BACKEND="vulkan")
            env.pop("WAYLAND_DISPLAY", None)
            # the viewer always starts a local gRPC server: keep it on loopback (its default bind
            # is 0.0.0.0) and on a free port of its own (--new), never joining another viewer
            viewer_proc = subprocess.Popen([str(viewer), "--bind", "127.0.0.1", "--new", "--window-size", window,
                                            "--screenshot-to", str(png), str(rrd), str(rbl)], env=env, stdin=subprocess.DEVNULL,
                                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
            try:
                out, _ = viewer_proc.communicate(timeout=timeout)
            except subprocess.TimeoutExpired:
                viewer_proc.kill()
                out, _ = viewer_proc.communicate()
                raise ScreenshotError(f"the viewer took more than {timeout:.0f} s; last output: "
                                      f"{out.decode(errors='replace')[-800:]}") from None
        if viewer_proc.returncode != 0 or not png.is_file():
            raise ScreenshotError(f"the viewer exited {viewer_proc.returncode} without {png}: "
                                  f"{out.decode(errors='replace')[-800:]}")
    finally:
        xvfb.terminate()
        try:
            xvfb.wait(timeout=10)
        except subprocess.TimeoutExpired:
            xvfb.kill()
