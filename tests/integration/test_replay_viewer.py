"""The real Rerun viewer, headless (Xvfb + Mesa software Vulkan), renders nlg-replay's recording
with its blueprint to a PNG that is not blank: the DOF panels' series colours are on it, the hub
acceleration line beside the strut's, the phase-plane trail and the peak-vs-speed curves in the
third column; two runs overlaid show both runs' colours in the DOF panels.

Set-up: the Debian packages xvfb, mesa-vulkan-drivers and libgl1-mesa-dri are installed here with
apt-get when missing and the suite runs as root (CI does); otherwise the test fails and says the
apt-get command.  It never skips silently.
"""
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from nlg_sim_pkg.replay import convert, plots, screenshot, synthetic

NLG_REPLAY = Path(sys.prefix) / 'bin' / 'nlg-replay'


@pytest.fixture(scope='module')
def headless_viewer():
    try:
        screenshot.ensure_packages(install=True)
    except screenshot.ScreenshotError as exc:
        pytest.fail(str(exc))


def colour_pixels(rgb: np.ndarray, colour, tol=12) -> int:
    return int(np.count_nonzero(np.all(np.abs(rgb.astype(int) - np.array(colour)) <= tol, axis=-1)))


@pytest.mark.slow
@pytest.mark.timeout(250)
@pytest.mark.xdist_group('viewer')  # one shot at a time: each uses both cores (llvmpipe)
def test_screenshot_of_the_replay_is_produced_and_not_blank(headless_viewer, tmp_path):
    synthetic.write_bag(tmp_path / 'run', synthetic.analytic_series(duration=2.0, rate=1000.0))
    png = tmp_path / 'replay.png'
    proc = subprocess.run([str(NLG_REPLAY), str(tmp_path / 'run'), '--save', str(tmp_path / 'run.rrd'),
                           '--screenshot', str(png)], capture_output=True, text=True, timeout=230)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert png.is_file()
    rgb = np.asarray(Image.open(png).convert('RGB'))
    h, w, _ = rgb.shape
    assert w >= 1600 and h >= 900, rgb.shape
    assert rgb.std() > 20.0, f'pixel std {rgb.std():.1f}: a blank or uniform image'
    quantised = (rgb // 16).reshape(-1, 3).astype(np.int64)
    distinct = np.unique(quantised[:, 0] * 256 + quantised[:, 1] * 16 + quantised[:, 2]).size
    assert distinct >= 64, f'only {distinct} distinct colours'
    # The series colours of the five DOF panels are drawn (the blueprint applied, plots rendered).
    for d in plots.DERIVED[:5]:
        assert colour_pixels(rgb, d.color) > 200, f'{d.label}: colour {d.color} not on the screenshot'
    # The white phase-plane and profile panels are there.
    assert colour_pixels(rgb, (255, 255, 255), tol=2) > 0.1 * w * h
    # Both acceleration lines are visible: the hub's dark blue is drawn over the strut's orange.
    middle = rgb[:, int(0.31 * w):int(0.61 * w)]
    strut, hub = plots.DERIVED[5], plots.DERIVED[6]
    assert colour_pixels(middle, strut.color) > 200 and colour_pixels(middle, hub.color) > 200
    # Third column: the phase-plane trail (θ's red) in its top part, the peak-vs-speed curves below it.
    third = rgb[:, int(0.63 * w):]
    assert colour_pixels(third[: int(0.42 * h)], plots.DERIVED[1].color) > 200, 'no phase-plane trail'
    peaks = third[int(0.45 * h): int(0.72 * h)]
    assert colour_pixels(peaks, plots.DERIVED[1].color) > 100 and colour_pixels(peaks, strut.color) > 100, \
        'no peak-vs-speed curves'


@pytest.mark.slow
@pytest.mark.timeout(250)
@pytest.mark.xdist_group('viewer')  # one shot at a time: each uses both cores (llvmpipe)
def test_two_runs_are_overlaid_in_the_viewer(headless_viewer, tmp_path):
    series = synthetic.analytic_series(duration=2.0, rate=500.0)
    synthetic.write_bag(tmp_path / 'a', series)
    synthetic.write_bag(tmp_path / 'b', {**series, 'psi': series['psi'] * 3, 'alpha': series['alpha'] * 3})
    png = tmp_path / 'two.png'
    proc = subprocess.run([str(NLG_REPLAY), str(tmp_path / 'a'), str(tmp_path / 'b'), '--save',
                           str(tmp_path / 'two.rrd'), '--screenshot', str(png)], capture_output=True, text=True,
                          timeout=230)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    rgb = np.asarray(Image.open(png).convert('RGB'))
    h, w, _ = rgb.shape
    lower_dofs = rgb[int(0.45 * h):, : int(0.3 * w)]  # the α, Δ and ψ panels
    for colour in convert.RUN_COLORS[:2]:  # each run in its colour in every DOF panel
        assert colour_pixels(lower_dofs, colour) > 300, f'run colour {colour} missing'
    for d in plots.DERIVED[2:5]:  # not the one-run colours
        assert colour_pixels(lower_dofs, d.color) < 50, d.label
