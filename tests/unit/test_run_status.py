"""The /diagnostics level and message of gear_dynamics (nodes/gear/run_status.py): one rule, in order."""

import pytest

from nlg_sim_pkg.nodes.gear.run_status import ERROR, OK, WARN, RunFigures, RunView, run_status, status_values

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


def test_status_values_carry_the_window_and_say_nan_where_a_figure_does_not_apply():
    view = RunView(**RUNNING, excitation_age_s=0.0123, torque_publishers=1)
    lateness = [0.0001 * k for k in range(1, 101)]  # 0.1 .. 10 ms
    figures = RunFigures(clock_mode='realtime', step=2500, dt=0.001, real_time_factor=0.99871,
                         counts=dict(late_ticks=3, rejected_torques=2), lateness_s=lateness,
                         run_lateness_p99_s=0.0099, run_lateness_max_s=0.01, pacer_scheduling='SCHED_FIFO 50')
    values = status_values(view, figures)
    assert values['sim_time_s'] == '2.500000' and values['steps'] == '2500'
    assert values['real_time_factor'] == '0.9987' and values['late_ticks'] == '3' and values['rejected_torques'] == '2'
    assert values['tick_lateness_max_ms'] == '10.0000' and float(values['tick_lateness_p50_ms']) == pytest.approx(5.05)
    assert values['tick_lateness_run_p99_ms'] == '9.900' and values['excitation_age_s'] == '0.012'
    assert values['pacer_scheduling'] == 'SCHED_FIFO 50' and 'waiting_for' not in values
    assert all(isinstance(v, str) for v in values.values())
    # lockstep: no tick lateness, no excitation age, the wait named
    stalled = RunView(lockstep=True, started=True, waiting_for='the steering torque stamped 1.0 s', waited_s=2.5)
    values = status_values(stalled, RunFigures(clock_mode='lockstep', step=1000, dt=0.001, real_time_factor=0.0,
                                               counts={}, shows_wait=True, controller_in_loop=True))
    assert values['tick_lateness_p99_ms'] == 'nan' and values['excitation_age_s'] == 'nan'
    assert values['waiting_for'] == 'the steering torque stamped 1.0 s' and values['waiting_s'] == '2.500'
    assert values['controller_in_loop'] == 'True' and 'pacer_scheduling' not in values
