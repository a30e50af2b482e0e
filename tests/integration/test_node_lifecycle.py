"""Every node, in every clock mode it has, ends with exit code 0 on SIGINT and on SIGTERM, its
log holds no traceback, abort or FATAL line, and it leaves none of its Fast DDS shared-memory segments
in /dev/shm (its participant's, read from /proc/PID/maps while it runs). (How soon it ends is timing: the test waits up to
20 s, the nodes look at their stop flag every 0.1 s.)"""
import re
import signal
import time
from pathlib import Path

import pytest
from node_procs import dump_and_kill, start_node

# (node, parameters): each clock mode a node has, each node under a name of its own; the lockstep
# runway asks the lockstep gear for dt and the sim-time ramp for the ramp
CASES = {
    'gear_dynamics realtime': ('gear_dynamics', {}),
    'gear_dynamics fast': ('gear_dynamics', {'clock_mode': 'fast'}),
    'gear_dynamics lockstep': ('gear_dynamics', {'clock_mode': 'lockstep', 'controller_in_loop': 'true'}),
    'runway realtime': ('runway', {}),
    'runway fast': ('runway', {'clock_mode': 'fast', 'use_sim_time': 'true'}),
    'runway lockstep': ('runway', {'clock_mode': 'lockstep', 'use_sim_time': 'true',
                                   'gear_node': 'gear_dynamics_lockstep', 'ramp_node': 'speed_ramp_sim_time'}),
    'speed_ramp': ('speed_ramp', {}),
    'speed_ramp sim time': ('speed_ramp', {'use_sim_time': 'true'}),
    'shimmy_damper': ('shimmy_damper', {}),
    'recorder': ('recorder', {'output_dir': 'bag'}),
    'recorder sim time': ('recorder', {'output_dir': 'bag', 'use_sim_time': 'true'}),
}
# a line each node logs once it is constructed (rclpy initialised, its signal handlers installed)
STARTED = {'gear_dynamics': 'waiting for', 'runway': 'runway', 'speed_ramp': 'ramp', 'shimmy_damper': 'T = -',
           'recorder': 'topics to'}
BAD = ('Traceback', 'terminate called', 'FATAL', 'Aborted')
# a participant's own segment is the one whose lock file ("_el") it holds open; it also maps its peers'
# segments, and the port segments (fastrtps_portNNNN) are shared by the domain's processes
OWN_LOCK = re.compile(r'^(/dev/shm/fastrtps_[0-9a-f]{16})_el$')


def participant_segments(pid):
    """The Fast DDS participant segment of process pid, with its lock file."""
    fds = Path(f'/proc/{pid}/fd')
    found = set()
    for fd in fds.iterdir():
        try:
            target = fd.readlink()
        except OSError:  # closed meanwhile
            continue
        if (m := OWN_LOCK.match(str(target))):
            found.add(m.group(1))
    return {Path(name) for f in found for name in (f, f + '_el')}


@pytest.mark.timeout(120)
@pytest.mark.parametrize('signum', [signal.SIGINT, signal.SIGTERM], ids=['sigint', 'sigterm'])
def test_every_node_in_every_clock_mode_exits_cleanly_on_a_signal(tmp_path, signum):
    procs = {}
    for case, (name, params) in CASES.items():
        workdir = tmp_path / case.replace(' ', '_')
        workdir.mkdir()
        procs[case] = start_node(name, workdir, node_name=case.replace(' ', '_'), **params)
    try:
        deadline = time.monotonic() + 60
        up = lambda case: STARTED[CASES[case][0]] in procs[case].log_path.read_text()  # noqa: E731
        while time.monotonic() < deadline and not all(up(c) for c in procs):
            assert all(p.poll() is None for p in procs.values()), {c: p.poll() for c, p in procs.items()}
            time.sleep(0.1)
        assert all(up(c) for c in procs), [c for c in procs if not up(c)]
        segments = {case: participant_segments(p.pid) for case, p in procs.items()}
        assert all(segments.values()), segments  # each node has one (the shared-memory transport is on)
        for p in procs.values():
            p.send_signal(signum)
        codes = {}
        for case, p in procs.items():
            try:
                codes[case] = p.wait(timeout=30)
            except Exception:
                dump_and_kill(p)  # its stacks, in its log
                codes[case] = f'did not end: {p.log_path.read_text()[-3000:]}'
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.kill()
                p.wait()
    assert all(code == 0 for code in codes.values()), {case: code for case, code in codes.items() if code != 0}
    for case, p in procs.items():
        text = p.log_path.read_text()
        assert not any(bad in text for bad in BAD), (case, text[-3000:])
    left = {case: sorted(str(f) for f in files if f.exists()) for case, files in segments.items()}
    assert not any(left.values()), {case: files for case, files in left.items() if files}
