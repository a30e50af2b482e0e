"""The /diagnostics level and message of gear_dynamics (nodes/gear/run_status.py): one rule, in order."""

import pytest

from nlg_sim_pkg.nodes.gear.run_status import ERROR, OK, WARN, RunView, run_status

RUNNING = dict(lockstep=False, started=True)


def test_a_running_run_is_ok_and_nothing_else_is():
    assert run_status(RunView(**RUNNING)) == (OK, 'running')
    not_ok = [RunView(**RUNNING, diverged='theta = 0.6 beyond +/-0.5 at t = 1 s'),
              RunView(**RUNNING, excitation_lost=True, excitation_age_s=1.2),
              RunView(lockstep=True, started=True, stall_level=WARN, waiting_for='excitation stamped 0.5'),
              RunView(lockstep=False, started=False),
              RunView(**RUNNING, holding=True, waiting_for='the first steering torque'),
              RunView(**RUNNING, torque_stale=True),
              RunView(**RUNNING, torque_publishers=2)]
    assert all(run_status(v)[0] != OK for v in not_ok)


def test_the_first_rule_that_holds_decides():
    # diverged beats everything; a lost excitation beats a stale torque; a stall names its wait
    everything = RunView(lockstep=False, started=True, diverged='x', excitation_lost=True, torque_stale=True)
    assert run_status(everything) == (ERROR, 'diverged: x')
    lost = RunView(**RUNNING, excitation_lost=True, excitation_age_s=3.0, torque_stale=True,
                   excitation_loss_policy='zero')
    assert run_status(lost) == (WARN, 'runway excitation lost for 3.0 s (excitation_loss: zero)')
    stall = RunView(lockstep=True, started=True, stall_level=ERROR, waiting_for='steering torque stamped 1.0',
                    waited_s=12.0)
    assert run_status(stall) == (ERROR, 'stalled for 12.0 s: waiting for steering torque stamped 1.0')


@pytest.mark.parametrize('age, level', [(9.9, WARN), (10.0, ERROR)])
def test_a_lost_excitation_becomes_an_error_after_the_stall_error_timeout(age, level):
    assert run_status(RunView(**RUNNING, excitation_lost=True, excitation_age_s=age, error_after_s=10.0))[0] == level


def test_a_short_lockstep_wait_is_not_a_stall_but_a_run_not_started_says_what_it_waits_for():
    assert run_status(RunView(lockstep=True, started=True, stall_level=OK, waiting_for='x')) == (OK, 'running')
    assert run_status(RunView(lockstep=True, started=False)) == (WARN, 'waiting for /runway/excitation')
    assert run_status(RunView(lockstep=True, started=False, waiting_for='1 reliable subscriber(s) of /gear/state')) \
        == (WARN, 'waiting for 1 reliable subscriber(s) of /gear/state')
    assert run_status(RunView(**RUNNING, torque_publishers=3))[1].startswith('3 publishers on /gear/steering_torque')
