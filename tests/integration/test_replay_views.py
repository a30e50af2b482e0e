"""What nlg-replay's views show, read back from the .rrd and the blueprint: every time-series
panel's vertical range holds its data (nothing clipped, constants not squashed); the phase plane
is a connected trail θ against (dθ/dt)/ω limited to the last few periods before the cursor; the
peak-vs-speed envelope of a ramp with the critical speeds of the configuration marked; two runs
overlaid in one recording, each under its own prefix, one panel per quantity holding both."""
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest
import rerun.blueprint as rrb
from rerun.chunk import RrdReader

from nlg_sim_pkg.replay import bag, blueprint, columns, critical, plots, readback, send, synthetic

NLG_REPLAY = Path(sys.prefix) / 'bin' / 'nlg-replay'
KMH = 3.6


def replay(*args, check=True):
    proc = subprocess.run([str(NLG_REPLAY), *map(str, args)], capture_output=True, text=True, timeout=120)
    if check:
        assert proc.returncode == 0, proc.stdout + proc.stderr
    return proc


def slow_ramp(scale_theta=1.0):
    """The analytic run with the speed ramped 1 -> 5 m/s (3.6 -> 18 km/h: across baseline.yaml's
    in-gap critical speed, 10.8 km/h), a spike in F_zex and θ scaled by ``scale_theta``."""
    s = synthetic.analytic_series(duration=2.0, rate=1000.0)
    s['speed'] = 1.0 + 2.0 * s['time']
    s['vertical_force'] = s['vertical_force'].copy()
    s['vertical_force'][1234] = 40.0 * np.abs(s['vertical_force']).max()
    for k in ('theta', 'theta_dot'):
        s[k] = s[k] * scale_theta
    return s


def entity_values(rrd, entity, component):
    """(sim_time ns, values) of one component of one entity, in time order."""
    times, values = [], []
    for chunk in RrdReader(rrd).stream():
        if chunk.entity_path != entity:
            continue
        b = chunk.to_record_batch()
        if component in b.schema.names and 'sim_time' in b.schema.names:
            times.append(b.column('sim_time').cast(pa.int64()).to_numpy())
            values.extend(b.column(component).to_pylist())
    t = np.concatenate(times) if times else np.zeros(0, np.int64)
    order = np.argsort(t, kind='stable')
    return t[order], [values[i] for i in order]


def static_values(rrd, entity, component):
    for chunk in RrdReader(rrd).stream():
        b = chunk.to_record_batch()
        if chunk.entity_path == entity and component in b.schema.names and 'sim_time' not in b.schema.names:
            return b.column(component).to_pylist()[0]
    raise AssertionError(f'{entity} {component} not sent')


def views(container):
    for item in getattr(container, 'contents', []) or []:
        if isinstance(item, rrb.View):
            yield item
        else:
            yield from views(item)


def read_facts(path):
    scans = bag.open_scans(Path(path), lambda line: None)
    try:
        topics = columns.build(scans)
    finally:
        for s in scans:
            s.close()
    return topics, send.facts(topics)


@pytest.fixture(scope='module')
def ramp_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp('views')
    series = slow_ramp()
    synthetic.write_bag(tmp / 'ramp', series)
    proc = replay(tmp / 'ramp', '--save', tmp / 'ramp.rrd')
    return tmp, series, proc.stdout


def test_every_time_series_panel_holds_its_data_with_a_margin(ramp_run):
    tmp, series, _ = ramp_run
    topics, known = read_facts(tmp / 'ramp')
    bp = blueprint.build([blueprint.Run('', '', known)])
    overview = bp.root_container.contents[0]
    checked = 0
    for view in views(overview):
        if not isinstance(view, rrb.TimeSeriesView):
            continue
        lo, hi = view.properties['ScalarAxis'].range.as_arrow_array().to_pylist()[0]
        values = []
        for d in plots.DERIVED:  # the panel's series (views.contents: the entities that hold them)
            if str(view.name) != (d.label if d.entity.startswith('/plots/dof/') else d.panel):
                continue
            where, _, _, raw = known['series'][d.entity]
            assert (send.topic_entity(where) if raw else where) in view.contents, (d.entity, view.contents)
            values.append(topics[d.topic].fields[d.field][1] * d.scale)
            checked += 1
        values = np.concatenate(values)
        span = values.max() - values.min()
        if span > 0:  # every trace inside, with a margin on both sides (the F_zex spike too)
            assert lo < values.min() - 0.05 * span and hi > values.max() + 0.05 * span, (view.contents, lo, hi)
            assert hi - lo < 1.5 * span, (view.contents, lo, hi)
        else:  # a constant is drawn inside a range around it, not on an edge
            assert lo < values.min() <= values.max() < hi, (view.contents, lo, hi)
    assert checked == len(plots.DERIVED)
    # drawn with min/max aggregation: the envelope survives more points than pixels (5 = MinMax)
    assert static_values(tmp / 'ramp.rrd', '/plots/gear', 'SeriesLines:aggregation_policy') == [5]
    assert plots.axis_range(np.full(10, 0.0)) == (-1.0, 1.0)
    assert plots.axis_range(np.full(10, 300.0)) == (285.0, 315.0)


def test_phase_plane_is_a_connected_trail_of_the_last_periods(ramp_run):
    tmp, series, _ = ramp_run
    t, strips = entity_values(tmp / 'ramp.rrd', plots.PHASE + '/trail', 'LineStrips2D:strips')
    segments = np.array([s[0] for s in strips])  # one 2-point strip a row
    assert segments.shape[1:] == (2, 2) and len(strips) > 100
    np.testing.assert_allclose(segments[1:, 0], segments[:-1, 1])  # a line: each segment starts where the last ended
    _, known = read_facts(tmp / 'ramp')
    omega = known['omega']  # rms(dθ/dt)/rms(θ): the analytic mode's 2π·8 Hz
    assert abs(omega - 2 * np.pi * 8.0) < 0.02 * omega
    idx = np.round(t * 1e-6).astype(int)  # 1 kHz samples
    np.testing.assert_allclose(segments[:, 1, 0], np.degrees(series['theta'][idx]), rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(segments[:, 1, 1], -np.degrees(series['theta_dot'][idx]) / omega, rtol=1e-5, atol=1e-6)
    (phase,) = [v for v in views(blueprint.build([blueprint.Run('', '', known)]).root_container)
                if v.name and str(v.name).startswith('phase plane')]
    assert phase is not None


def test_phase_view_time_range_is_the_last_cycles(ramp_run):
    tmp, _, _ = ramp_run
    _, known = read_facts(tmp / 'ramp')
    view = blueprint._phase_view([blueprint.Run('', '', known)])
    trail_s = plots.PHASE_TRAIL_CYCLES * 2 * np.pi / known['omega']  # 4 periods: more than 50 samples at 1 kHz
    assert known['trail_s'] == pytest.approx(trail_s)
    # the same as a range from `trail_s` before the cursor to the cursor (not from -infinity)
    expected = rrb.Spatial2DView(origin='/', time_ranges=[rrb.VisibleTimeRange(
        'sim_time', start=rrb.TimeRangeBoundary.cursor_relative(seconds=-trail_s),
        end=rrb.TimeRangeBoundary.cursor_relative())])
    whole = rrb.Spatial2DView(origin='/', time_ranges=[rrb.VisibleTimeRange(
        'sim_time', start=rrb.TimeRangeBoundary.infinite(), end=rrb.TimeRangeBoundary.cursor_relative())])
    got = view.properties['VisibleTimeRanges'].ranges.as_arrow_array()
    assert got.equals(expected.properties['VisibleTimeRanges'].ranges.as_arrow_array())
    assert not got.equals(whole.properties['VisibleTimeRanges'].ranges.as_arrow_array())
    assert 0.3 < trail_s < 0.7  # 4 periods of the 8 Hz mode


def test_peak_vs_speed_envelope_marks_the_in_gap_critical_speed(ramp_run):
    tmp, series, stdout = ramp_run
    kmh = series['speed'] * KMH
    centres, peaks = plots.peak_envelope(kmh, np.degrees(series['theta']))
    for c, p in zip(centres, peaks):  # brute force: the max |θ| of the samples in each bin
        inside = (kmh >= c - plots.PEAK_BIN_KMH / 2) & (kmh < c + plots.PEAK_BIN_KMH / 2)
        assert p == pytest.approx(np.abs(np.degrees(series['theta'][inside])).max())
    (line,) = static_values(tmp / 'ramp.rrd', plots.PEAKS + '/theta/curve/0', 'LineStrips2D:strips')
    line = np.array(line)
    assert line.shape == (centres.size, 2)
    heights = -line[:, 1]  # up is -y in a 2-D view
    np.testing.assert_allclose(heights / heights.max(), peaks / peaks.max(), rtol=1e-5)
    marks = critical.marks(None, 30.0)
    assert marks.in_gap_kmh and 10.0 < marks.in_gap_kmh[0] < 11.5 and marks.linear_kmh == ()
    labels = static_values(tmp / 'ramp.rrd', plots.PEAKS + '/theta/critical', 'LineStrips2D:labels')
    assert labels == [f'V_cr in gap {marks.in_gap_kmh[0]:.0f}']
    (mark,) = static_values(tmp / 'ramp.rrd', plots.PEAKS + '/theta/critical', 'LineStrips2D:strips')
    lo, hi = kmh.min(), kmh.max()  # the mark sits where 10.8 km/h is on the speed axis of the curve
    x_of = np.interp(marks.in_gap_kmh[0], [lo, hi], [-10.0, 10.0])
    assert mark[0][0] == pytest.approx(x_of, abs=1e-4)
    assert 'in gap 10.8' in stdout and 'baseline.yaml' in stdout


def test_the_critical_speeds_are_marked_without_scipy(ramp_run):
    # scipy's import (~0.4 s of CPU) was a sixth of a 5-minute bag's replay: core.stability's
    # scan needs numpy alone now; the whole CLI on a ramp (the marks drawn) imports no scipy
    tmp, _, _ = ramp_run
    proc = subprocess.run([sys.executable, '-X', 'importtime', '-m', 'nlg_sim_pkg.tools.replay', str(tmp / 'ramp'),
                           '--save', str(tmp / 'no_scipy.rrd')], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert 'in gap 10.8' in proc.stdout
    imported = {line.rsplit('|', 1)[-1].strip() for line in proc.stderr.splitlines() if line.startswith('import time:')}
    assert 'nlg_sim_pkg.core.stability' in imported
    assert not any(name.split('.')[0] == 'scipy' for name in imported)


def test_no_peak_view_without_a_ramp(tmp_path):
    s = synthetic.analytic_series(duration=1.0, rate=200.0)
    s['speed'] = np.full_like(s['time'], 30.0)
    synthetic.write_bag(tmp_path / 'steady', s)
    _, known = read_facts(tmp_path / 'steady')
    assert 'peaks' not in known


def test_two_runs_are_overlaid_one_panel_per_quantity(tmp_path):
    synthetic.write_bag(tmp_path / 'damper_on', slow_ramp())
    synthetic.write_bag(tmp_path / 'damper_off', slow_ramp(scale_theta=2.5))
    proc = replay(tmp_path / 'damper_on', tmp_path / 'damper_off', '--save', tmp_path / 'both.rrd')
    assert 'damper_on: /gear/state' in proc.stdout and 'damper_off: /gear/state' in proc.stdout
    expected = slow_ramp()
    series = readback.read(tmp_path / 'both.rrd')
    for run, scale in (('damper_on', 1.0), ('damper_off', 2.5)):
        np.testing.assert_array_equal(series[f'/{run}/gear/state/yaw_angle'].values, expected['theta'] * scale)
        np.testing.assert_allclose(series[f'/{run}/plots/dof/theta'].values, np.degrees(expected['theta'] * scale))
    # the blueprint (inside the .rrd and in the .rbl): the θ panel holds both runs, its range both
    runs = [blueprint.Run(r, '/' + r, read_facts(tmp_path / r)[1]) for r in ('damper_on', 'damper_off')]
    bp = blueprint.build(runs)
    (theta,) = [v for v in views(bp.root_container) if isinstance(v, rrb.TimeSeriesView)
                and str(v.name) == plots.DERIVED[1].label]
    assert theta.contents == ['/damper_on/plots/gear', '/damper_off/plots/gear']  # θ: a series of each
    lo, hi = theta.properties['ScalarAxis'].range.as_arrow_array().to_pylist()[0]
    assert hi > np.degrees(expected['theta']).max() * 2.5
    (phase,) = [v for v in views(bp.root_container) if isinstance(v, rrb.Spatial2DView) and 'phase' in str(v.name)]
    assert phase.contents[1:] == ['/damper_on/plots/phase_plane/trail', '/damper_off/plots/phase_plane/trail']
    for key in ('theta', 'lateral_acceleration'):
        static_values(tmp_path / 'both.rrd', f'{plots.PEAKS}/{key}/curve/0', 'LineStrips2D:strips')
        static_values(tmp_path / 'both.rrd', f'{plots.PEAKS}/{key}/curve/1', 'LineStrips2D:strips')
    blueprints = RrdReader(tmp_path / 'both.rrd').blueprints()
    assert [b.application_id for b in blueprints] == ['nlg_sim']


@pytest.mark.parametrize('content, needle', [(None, 'no such parameter file'), ('gear: {m: 1}\n', 'missing key')])
def test_a_missing_or_bad_config_is_one_line(tmp_path, content, needle):
    synthetic.write_bag(tmp_path / 'run', synthetic.analytic_series(duration=0.2, rate=100.0))
    config = tmp_path / 'params.yaml'
    if content is not None:
        config.write_text(content)
    proc = replay(tmp_path / 'run', '--save', tmp_path / 'x.rrd', '--config', config, check=False)
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert '--config' in proc.stderr and needle in proc.stderr
    assert not (tmp_path / 'x.rrd').exists()  # refused before the bag was read


def test_a_sparse_recording_keeps_fifty_samples_in_the_trail(tmp_path):
    """States at 40 Hz of the 8 Hz mode: 4 periods would be 20 samples; the trail keeps 50."""
    synthetic.write_bag(tmp_path / 'sparse', synthetic.analytic_series(duration=3.0, rate=40.0))
    _, known = read_facts(tmp_path / 'sparse')
    assert known['trail_s'] == pytest.approx(plots.PHASE_TRAIL_MIN_SAMPLES / 40.0)


def test_a_bad_second_bag_is_one_line_and_leaves_no_recording(tmp_path):
    synthetic.write_bag(tmp_path / 'good', synthetic.analytic_series(duration=0.2, rate=100.0))
    proc = replay(tmp_path / 'good', tmp_path / 'missing', '--save', tmp_path / 'both.rrd', check=False)
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert 'no such bag' in proc.stderr and not (tmp_path / 'both.rrd').exists()
    proc = replay(tmp_path / 'missing', '--save', tmp_path / 'one.rrd', check=False)
    assert proc.returncode == 2 and not (tmp_path / 'one.rrd').exists()


def test_a_failed_replay_keeps_an_earlier_recording_and_leaves_no_part(tmp_path):
    # the recording is written beside (OUT.rrd.part) and renamed once complete: a replay that fails
    # (here its second bag) leaves the OUT.rrd of an earlier replay as it was
    synthetic.write_bag(tmp_path / 'good', synthetic.analytic_series(duration=0.2, rate=100.0))
    replay(tmp_path / 'good', '--save', tmp_path / 'out.rrd')
    before = (tmp_path / 'out.rrd').read_bytes()
    proc = replay(tmp_path / 'good', tmp_path / 'missing', '--save', tmp_path / 'out.rrd', check=False)
    assert proc.returncode == 2
    assert (tmp_path / 'out.rrd').read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ['good', 'out.rbl', 'out.rrd']
