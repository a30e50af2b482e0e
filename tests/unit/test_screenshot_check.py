"""The screenshot's data check (replay/screenshot.py shows_data): a shot of the viewer's grey frame
alone (taken before the recordings were in) is told from one with traces drawn."""
import numpy as np
from PIL import Image

from nlg_sim_pkg.replay.screenshot import shows_data


def _png(tmp_path, coloured_fraction):
    rgb = np.full((180, 320, 3), 13, dtype=np.uint8)  # the dark theme's background
    rgb[:20] = (40, 40, 44)  # grey UI bars
    rgb[30:32, :8] = (31, 119, 180)  # a few coloured icon pixels
    rows = int(coloured_fraction * rgb.shape[0])
    rgb[60:60 + rows, :] = (214, 39, 40)  # a trace's red, whole rows of it
    path = tmp_path / f'shot_{coloured_fraction}.png'
    Image.fromarray(rgb).save(path)
    return path


def test_a_grey_frame_with_a_few_icons_shows_no_data(tmp_path):
    assert not shows_data(_png(tmp_path, 0.0))


def test_a_frame_with_traces_shows_data(tmp_path):
    assert shows_data(_png(tmp_path, 0.02))
