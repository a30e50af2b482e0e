"""nlg-replay: a bag with known values (written with the mcap + mcap_ros2 writer, no recorder and
no ROS graph needed) becomes an .rrd that, read back with rerun.chunk, holds every numeric field
with the right values on a sim-time duration timeline, under the fixed application id, with the
blueprint inside; bad input gives one clear line and exit status 2."""
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest
from rerun.chunk import RrdReader

from nlg_sim_pkg.replay import readback, synthetic
from nlg_sim_pkg.replay.send import field_entity, topic_entity

NLG_REPLAY = Path(sys.prefix) / 'bin' / 'nlg-replay'
WALL_EPOCH_NS = 1_765_000_000 * 10**9  # a wall-clock start, December 2025


def replay(*args, check=True):
    proc = subprocess.run([str(NLG_REPLAY), *map(str, args)], capture_output=True, text=True, timeout=120)
    if check:
        assert proc.returncode == 0, proc.stdout + proc.stderr
    return proc


def read_rrd(path):
    """entity of each field -> (sim_time ns, log_time raw int64 or None, values), rows sorted by
    sim time (a topic's table split into its fields by readback)."""
    reader = RrdReader(path)
    (rec,) = reader.recordings()
    series = readback.read(path)
    out = {e: (s.sim_time_ns, s.log_time, s.values) for e, s in series.items()}
    types = {e: (s.sim_type, s.log_type) for e, s in series.items()}
    return rec, reader.blueprints(), out, types


@pytest.fixture(scope='module')
def series():
    return synthetic.analytic_series(duration=2.0, rate=1000.0)


@pytest.fixture(scope='module')
def converted(tmp_path_factory, series):
    """A rosbag2-style bag on a sim clock that starts at 0 (fast mode: stamps = log times = k·dt)."""
    tmp = tmp_path_factory.mktemp('replay')
    synthetic.write_bag(tmp / 'run', series)
    proc = replay(tmp / 'run', '--save', tmp / 'run.rrd')
    return tmp, proc.stdout, read_rrd(tmp / 'run.rrd')


def test_every_gear_and_excitation_field_has_the_published_values(converted, series):
    _, _, (_, _, data, _) = converted
    n = series['time'].size
    expected_t = np.round(series['time'] * 1e9).astype(np.int64)
    for topic, mapping in ((synthetic.GEAR_TOPIC, synthetic.GEAR_FIELDS),
                           (synthetic.EXCITATION_TOPIC, synthetic.EXCITATION_FIELDS)):
        for field, key in mapping.items():
            sim, _, values = data[field_entity(topic, field)]
            assert values.size == n, (topic, field)
            np.testing.assert_array_equal(sim, expected_t)
            np.testing.assert_array_equal(values, np.asarray(series[key], dtype=float), err_msg=f'{topic} {field}')
        sim, _, stamp = data[field_entity(topic, 'header.stamp')]
        np.testing.assert_allclose(stamp, expected_t * 1e-9, rtol=0, atol=1e-12)
        _, _, unloaded = data[field_entity(topic, 'wheel_unloaded')]
        np.testing.assert_array_equal(unloaded, series['wheel_unloaded'].astype(float))
    _, _, fp = data[field_entity(synthetic.GEAR_TOPIC, 'free_play_contact')]
    np.testing.assert_array_equal(fp, series['free_play_contact'].astype(float))
    _, _, step = data[field_entity(synthetic.GEAR_TOPIC, 'step')]
    np.testing.assert_array_equal(step, np.arange(n, dtype=float))


def test_no_field_is_missing_and_strings_are_reported(converted):
    _, stdout, (_, _, data, _) = converted
    gear = {e for e in data if e.startswith('/gear/state/')}
    # the float64 + 2 bool + step + run_id + header.stamp: every numeric field of GearState.msg
    assert len(gear) == len(synthetic.GEAR_FIELDS) + 5, sorted(gear)
    exc = {e for e in data if e.startswith('/runway/excitation/')}
    assert len(exc) == len(synthetic.EXCITATION_FIELDS) + 2, sorted(exc)
    assert 'header.frame_id' in stdout  # not numeric: said, not silently dropped


def test_diagnostics_numeric_values_become_series(converted, series):
    _, _, (_, _, data, _) = converted
    name = 'gear_dynamics: simulation'
    sim, _, steps = data[field_entity('/diagnostics', f'{name}/steps')]
    assert steps.size == 3  # 1 Hz over 2 s: t = 0, 1, 2
    np.testing.assert_array_equal(steps, [0.0, 1000.0, 2000.0])
    np.testing.assert_array_equal(sim, [0, 10**9, 2 * 10**9])
    _, _, level = data[field_entity('/diagnostics', f'{name}/level')]
    np.testing.assert_array_equal(level, 0.0)


def test_sim_time_is_a_duration_from_zero_under_the_fixed_application_id(converted):
    tmp, _, (rec, blueprints, data, types) = converted
    assert rec.application_id == 'nlg_sim'
    assert [b.application_id for b in blueprints] == ['nlg_sim']  # the blueprint travels inside the .rrd
    assert (tmp / 'run.rbl').is_file() and (tmp / 'run.rbl').stat().st_size > 0
    for entity, (sim_type, _) in types.items():
        assert pa.types.is_duration(sim_type), entity
    assert min(int(d[0][0]) for d in data.values()) == 0


def test_derived_views_are_in_engineering_units(converted, series):
    _, _, (_, _, data, _) = converted
    np.testing.assert_allclose(data['/plots/dof/y'][2], series['y'] * 1e3)
    np.testing.assert_allclose(data['/plots/dof/theta'][2], np.degrees(series['theta']))
    np.testing.assert_allclose(data['/plots/speed'][2], series['speed'] * 3.6)
    np.testing.assert_allclose(data['/plots/excitation/vertical_force'][2], series['vertical_force'] * 1e-3)


def test_phase_plane_and_profile_are_sent(converted, series):
    tmp, _, _ = converted
    chunks = [c for c in RrdReader(tmp / 'run.rrd').stream()]
    trail = [c.to_record_batch() for c in chunks if c.entity_path == '/plots/phase_plane/trail'
             and 'LineStrips2D:strips' in c.to_record_batch().schema.names]
    ends = np.array([s[0][1] for b in trail for s in b.column('LineStrips2D:strips').to_pylist()])
    assert ends.shape[1] == 2 and ends.shape[0] > 100  # the trail's segments (test_replay_views checks them)
    np.testing.assert_allclose(np.abs(ends[:, 0]).max(), np.degrees(np.abs(series['theta']).max()), rtol=2e-2)
    assert '/plots/runway_profile/tracks' in {c.entity_path for c in chunks}


def test_the_command_ends_with_everything_written(converted, tmp_path):
    # nlg-replay ends without the interpreter's teardown (tools.replay.run): the recording must be
    # closed by then (its footer, written when it is disconnected, at the end of the file), the
    # .rbl written, stdout flushed; an error is still its line and exit status 2
    tmp, stdout, _ = converted
    assert (tmp / 'run.rrd').read_bytes()[-12:-4] == b'RRF2FOOT'
    assert stdout.startswith('nlg-replay: ') and '  time: ' in stdout
    proc = replay(tmp_path / 'missing', '--save', tmp_path / 'x.rrd', check=False)
    assert proc.returncode == 2 and proc.stderr.startswith('nlg-replay: error: ') and proc.stderr.count('\n') == 1


def test_wall_clock_log_time_and_wall_stamped_diagnostics_map_onto_sim_time(tmp_path, series):
    """A bare .mcap whose log times are wall-clock dates, the simulation stamping from 0 and the
    diagnostics stamped with the wall clock: sim_time still starts at 0 for every topic, and
    log_time is a timestamp timeline."""
    mcap = synthetic.write_bag(tmp_path / 'fast.mcap', series, log_offset_ns=WALL_EPOCH_NS,
                               diagnostics_stamp_offset_ns=WALL_EPOCH_NS, bare_mcap=True)
    replay(mcap, '--save', tmp_path / 'fast.rrd')
    _, _, data, types = read_rrd(tmp_path / 'fast.rrd')
    sim, log, _ = data[field_entity(synthetic.GEAR_TOPIC, 'lateral_deflection')]
    np.testing.assert_array_equal(sim, np.round(series['time'] * 1e9).astype(np.int64))
    np.testing.assert_array_equal(log, sim + WALL_EPOCH_NS)
    assert pa.types.is_timestamp(types[field_entity(synthetic.GEAR_TOPIC, 'speed')][1])
    dsim, _, _ = data[field_entity('/diagnostics', 'gear_dynamics: simulation/steps')]
    np.testing.assert_array_equal(dsim, [0, 10**9, 2 * 10**9])


@pytest.mark.parametrize('args, needle', [
    (['/nonexistent/bag', '--save', 'x.rrd'], 'no such bag'),
    (['{tmp}/empty', '--save', '{tmp}/x.rrd'], 'no .mcap file'),
    (['{tmp}/not.mcap', '--save', '{tmp}/x.rrd'], 'unreadable MCAP'),
    (['{tmp}', '--save', '{tmp}/x.txt'], 'wants a .rrd'),
    (['{tmp}'], 'say what to do'),
])
def test_bad_input_is_one_clear_line(tmp_path, args, needle):
    (tmp_path / 'not.mcap').write_bytes(b'this is not an mcap file')
    (tmp_path / 'empty').mkdir()
    proc = replay(*[a.format(tmp=tmp_path) for a in args], check=False)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], proc.stderr


def test_the_recorders_example_bag_replays_when_present(repo_root, tmp_path):
    bag = repo_root / 'bags' / 'example'
    if not (bag / 'metadata.yaml').is_file():
        pytest.skip('bags/example/ is missing')
    proc = replay(bag, '--save', tmp_path / 'example.rrd')
    _, _, data, _ = read_rrd(tmp_path / 'example.rrd')
    assert field_entity('/gear/state', 'lateral_deflection') in data, proc.stdout
    # topics stamped a little before the first state (runway samples) still start at >= 0
    assert min(int(d[0].min()) for d in data.values()) == 0


def _free_port():
    import socket
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def _listeners(port):
    """Local addresses listening on TCP ``port`` (from /proc/net/tcp and tcp6)."""
    found = []
    for table in ('/proc/net/tcp', '/proc/net/tcp6'):
        for line in Path(table).read_text().splitlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            addr, p = local.rsplit(':', 1)
            if state == '0A' and int(p, 16) == port:  # 0A: LISTEN
                found.append(addr)
    return found


@pytest.mark.timeout(90)
def test_serve_web_binds_127_0_0_1_only(converted):
    import time
    tmp, _, _ = converted
    web, grpc = _free_port(), _free_port()
    proc = subprocess.Popen([str(NLG_REPLAY), str(tmp / 'run'), '--save', str(tmp / 'web.rrd'), '--serve-web',
                             '--web-port', str(web), '--grpc-port', str(grpc), '--quiet'],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not (_listeners(web) and _listeners(grpc)):
            time.sleep(0.3)
        for port in (web, grpc):
            addrs = _listeners(port)
            assert addrs, f'nothing listens on {port}'
            assert all(a == '0100007F' for a in addrs), f'port {port} bound to {addrs}, want 127.0.0.1 only'
    finally:
        import os
        import signal
        os.killpg(proc.pid, signal.SIGINT)  # the group of this one nlg-replay: it and its viewer child
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def test_a_topic_is_one_entity_and_the_views_have_one_timeline(converted):
    """A topic's fields are one entity (a series a field: Rerun stores a row id and times per row
    and entity, so 22 entities cost ~10x one); the derived views carry sim_time only."""
    tmp, _, _ = converted
    timelines = {}
    for chunk in RrdReader(tmp / 'run.rrd').stream():
        names = chunk.to_record_batch().schema.names
        if 'Scalars:scalars' in names:
            timelines.setdefault(chunk.entity_path, set()).update(n for n in ('sim_time', 'log_time') if n in names)
    gear = topic_entity(synthetic.GEAR_TOPIC)
    assert timelines[gear] == {'sim_time', 'log_time'}
    assert field_entity(synthetic.GEAR_TOPIC, 'yaw_angle') not in timelines
    assert not any(e.startswith(gear + '/') for e in timelines)
    assert timelines['/plots/gear'] == {'sim_time'}  # the scaled views of /gear/state, one entity
