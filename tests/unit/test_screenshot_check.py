"""The screenshot's data check (replay/screenshot.py shows_data): a shot of the viewer's grey frame
alone (taken before the recordings were in) is told from one with traces drawn."""
import shutil
import time
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from nlg_sim_pkg.replay import screenshot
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


TRACES = ((31, 119, 180), (214, 39, 40))  # two runs' colours


def _page(tmp_path, name, traces=(), coloured_ui=True):
    """A shot: the viewer's dark frame, its coloured UI (the dataset page's blue selection bar and
    green time stamps: 0.6 % of the pixels, none in a trace colour), and the given traces' lines."""
    rgb = np.full((180, 320, 3), 13, dtype=np.uint8)
    if coloured_ui:
        rgb[20:24, :60] = (40, 110, 230)  # the selected dataset's bar
        rgb[40:41, :80] = (90, 200, 120)  # time stamps' green
    for i, colour in enumerate(traces):
        rgb[80 + 20 * i, 40:300] = colour
    path = tmp_path / f'{name}.png'
    Image.fromarray(rgb).save(path)
    return path


def test_the_viewers_dataset_page_does_not_show_the_recording_though_it_is_coloured(tmp_path):
    page = _page(tmp_path, 'page')
    assert shows_data(page)  # the check without trace colours was fooled (the CI failure at 19164c3)
    assert not shows_data(page, TRACES)
    assert not shows_data(_page(tmp_path, 'one', TRACES[:1]), TRACES)  # one run not drawn yet
    assert shows_data(_page(tmp_path, 'both', TRACES), TRACES)


def test_a_shot_without_the_recording_is_taken_again_and_the_last_one_kept(tmp_path, monkeypatch):
    shots = [_page(tmp_path, 'page'), _page(tmp_path, 'both', TRACES)]
    taken = []

    def shoot(viewer, rrd, rbl, png, window, timeout):
        taken.append(timeout)
        shutil.copy(shots[len(taken) - 1], png)

    monkeypatch.setattr(screenshot, '_shoot', shoot)
    png = tmp_path / 'shot.png'
    screenshot.take(Path('viewer'), Path('r.rrd'), Path('r.rbl'), png, timeout=100.0, trace_colours=TRACES)
    assert len(taken) == 2 and taken[1] < taken[0] <= 100.0  # the second within what was left
    assert shows_data(png, TRACES)


def test_a_shot_that_never_shows_the_recording_is_an_error_that_says_so(tmp_path, monkeypatch):
    clock = [0.0]

    def shoot(viewer, rrd, rbl, png, window, timeout):
        clock[0] += 40.0  # a shot of 40 s: after two, 20 s left < 1.2 x 40
        shutil.copy(_page(tmp_path, 'page'), png)

    monkeypatch.setattr(screenshot, '_shoot', shoot)
    monkeypatch.setattr(time, 'perf_counter', lambda: clock[0])
    with pytest.raises(screenshot.ScreenshotError, match=r'does not show the recording.* 2 shot\(s\) within 80 s'):
        screenshot.take(Path('viewer'), Path('r.rrd'), Path('r.rbl'), tmp_path / 'shot.png', timeout=100.0,
                        trace_colours=TRACES)
    assert (tmp_path / 'shot.png').is_file()  # left there to look at


def test_the_replay_names_the_colours_its_dof_panels_draw(tmp_path):
    from nlg_sim_pkg.replay import convert, plots, synthetic

    series = synthetic.analytic_series(duration=0.2, rate=500.0)
    for name in ('a', 'b'):
        synthetic.write_bag(tmp_path / name, series)
    one = convert.convert(tmp_path / 'a', tmp_path / 'one.rrd')
    assert one.trace_colours == [d.color for d in plots.DERIVED[:5]]
    two = convert.convert([tmp_path / 'a', tmp_path / 'b'], tmp_path / 'two.rrd')
    assert two.trace_colours == list(convert.RUN_COLORS[:2])
