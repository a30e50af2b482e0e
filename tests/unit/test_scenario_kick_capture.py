"""tools/scenario_disturbance.py: a kick after t = 0 waits for the kick's state on its own reader,
which can lag the reader the run's progress comes from; it is refused only once that reader has a
later state of the run without it (one writer's states arrive in order)."""
import yaml
from nlg_msgs.msg import GearState
from rclpy.serialization import serialize_message

from nlg_sim_pkg.scenario.schema import load
from nlg_sim_pkg.tools import scenario_disturbance


class Queue:
    """What the kick's reader has received and not yet handed out (PolledSubscription.take)."""

    def __init__(self):
        self.waiting = []

    def take(self, raw=True):
        out, self.waiting = self.waiting, []
        return out


def state(run_id, step):
    return GearState(run_id=run_id, step=step, yaw_angle=0.001 * step)


def kick_at_step_100(repo_root, tmp_path):
    doc = yaml.safe_load((repo_root / 'config/scenarios/damper_stabilises_unstable_gear.yaml').read_text())
    doc['faults']['initial_disturbance'] = {'at': 0.1, 'yaw_angle': 0.01}
    path = tmp_path / 'kick.yaml'
    path.write_text(yaml.safe_dump(doc))
    s = load(path)
    kick = object.__new__(scenario_disturbance.Disturbance)  # the logic alone: no node, no client
    kick._start(s, ('yaw_angle',), GearState)
    kick.kicked_run, kick._first, kick._states = 1, None, Queue()  # the plain reset done: run 1 is kicked
    return kick


class Client:
    def __init__(self):
        self.requests = []

    def service_is_ready(self):
        return True

    def call_async(self, request):
        self.requests.append(request)
        return None  # not done: the test stops at the request


def test_the_kick_waits_for_its_state_on_a_lagging_reader_and_is_refused_only_once_that_reader_passed_it(
        repo_root, tmp_path, monkeypatch):
    kick = kick_at_step_100(repo_root, tmp_path)
    assert kick.at_step == 100
    kick.client = Client()
    kick._request = lambda: ('kick from', kick.base.step)
    kick._states.waiting = [serialize_message(state(1, k)) for k in range(90, 96)]  # behind the progress
    assert kick.advance(state(1, 140), 10) == -1
    assert not kick.refused and kick.client.requests == []  # not refused: that reader has not got there
    kick._states.waiting = [serialize_message(state(1, k)) for k in range(96, 110)]
    kick.advance(state(1, 150), 10)
    assert not kick.refused and kick.client.requests == [('kick from', 100)]  # the kick, from step 100's state


def test_a_kick_whose_state_was_lost_is_refused_once_a_later_state_came_on_its_reader(repo_root, tmp_path):
    kick = kick_at_step_100(repo_root, tmp_path)
    kick.client = Client()
    kick._states.waiting = [serialize_message(state(1, k)) for k in (98, 99, 101, 102)]  # 100 lost
    assert kick.advance(state(1, 140), 10) == -1
    assert kick.refused == "the state of step 100 (the kick's) was not received" and kick.run_id == -1
    assert kick.client.requests == []
