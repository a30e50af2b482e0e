"""replay.reader: the first bag read by a forked child while the replay loads Rerun; what the
child hands over is what the process itself would have read (columns, facts, warnings), its
errors are raised again as they were, a dead or hung child is one line or ended, never a hang."""
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from nlg_sim_pkg.recording.errors import BagError
from nlg_sim_pkg.replay import convert, reader, synthetic

pytestmark = pytest.mark.skipif(not hasattr(os, 'fork'), reason='os.fork')


@pytest.fixture(scope='module')
def cut_bag(tmp_path_factory):
    """A 10-s bag cut after 80 % of its bytes (a killed recorder): read with a warning."""
    tmp = tmp_path_factory.mktemp('reader')
    mcap = synthetic.write_bag(tmp / 'run', synthetic.analytic_series(duration=10.0, rate=1000.0))
    data = mcap.read_bytes()
    cut = tmp / 'cut.mcap'
    cut.write_bytes(data[: int(len(data) * 0.8)])
    return cut


def child_pid(path, warnings):
    return os.getpid()


def test_the_child_hands_over_what_the_process_would_read(cut_bag):
    pending = reader.Pending(convert.read_run, cut_bag)
    assert pending.pid not in (0, os.getpid())
    (topics, known), said = pending.result()
    here: list[str] = []
    expected_topics, expected_known = convert.read_run(cut_bag, here)
    assert said == here and any('not finalised' in w for w in said)
    np.testing.assert_equal(known, expected_known)
    assert list(topics) == list(expected_topics)
    for name, t in topics.items():
        e = expected_topics[name]
        assert t.names == e.names and t.skipped == e.skipped
        np.testing.assert_array_equal(t.sim_time_ns, e.sim_time_ns)
        np.testing.assert_array_equal(t.log_time_ns, e.log_time_ns)
        for path in e.fields:
            for got, want in zip(t.fields[path], e.fields[path]):
                np.testing.assert_array_equal(got, want)
    assert pending.cpu_s > 0  # the child's own CPU time, reaped
    assert reader.Pending(child_pid, cut_bag).result()[0] != os.getpid()


def test_an_error_of_the_child_is_raised_as_it_was(tmp_path):
    bad = tmp_path / 'six.mcap'
    bad.write_bytes(b'\x89MCAP0')
    with pytest.raises(BagError) as here:
        convert.read_run(bad, [])
    with pytest.raises(BagError) as there:
        reader.Pending(convert.read_run, bad).result()
    assert str(there.value) == str(here.value)


def killed(path, warnings):
    os.kill(os.getpid(), signal.SIGKILL)


def hangs(path, warnings):
    time.sleep(3600)


def test_a_child_that_dies_is_one_line_and_a_hung_one_is_ended(tmp_path):
    with pytest.raises(BagError, match='ended before it had read the bag .killed by signal 9'):
        reader.Pending(killed, tmp_path / 'x.mcap').result()
    pending = reader.Pending(hangs, tmp_path / 'x.mcap')
    pid = pending.pid
    pending.cancel()  # returns once the child is reaped: no hang
    with pytest.raises(ProcessLookupError):
        os.kill(pid, 0)


def test_the_cli_forks_and_a_process_with_rerun_loaded_does_not(cut_bag, tmp_path, monkeypatch):
    # nlg-replay's own process (nothing loaded yet) forks; this one (pytest, Rerun imported) reads itself
    program = ('import sys; from nlg_sim_pkg.replay import convert; '
               'r = convert.convert(sys.argv[1], sys.argv[2]); print(r.read_in_child > 0, "rerun" in sys.modules)')
    for wanted, forked in (('1', 'True'), ('', 'False')):  # unset: in the process itself
        out = subprocess.run([sys.executable, '-c', program, str(cut_bag), str(tmp_path / 'a.rrd')], capture_output=True,
                             text=True, timeout=120, env={**os.environ, convert.CHILD_ENV: wanted})
        assert out.returncode == 0, out.stderr
        assert out.stdout.split() == [forked, 'True']
    import rerun  # noqa: F401  (as the demo has, having run its nodes)

    monkeypatch.setenv(convert.CHILD_ENV, '1')
    assert convert.convert(cut_bag, tmp_path / 'b.rrd').read_in_child == 0.0
