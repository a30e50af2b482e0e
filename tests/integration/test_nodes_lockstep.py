"""Lockstep clock over DDS: equivalence with the offline core.

Real node processes on loopback (helpers of test_nodes_live.py). In lockstep the gear node owns
/clock and advances step k -> k+1 only when the excitation stamped t_{k+1} (and, with
controller_in_loop, the torque answering the state at t_k) has arrived, so a run is
deterministic: the states equal the offline core's (core.scenario) to rounding.
"""
import numpy as np
import pytest
from nlg_sim_pkg.core import parameters
from nlg_sim_pkg.core.gear_model import GearModel
from nlg_sim_pkg.core.runway import RunwayRealisation, SpeedRamp, psd_for_class
from nlg_sim_pkg.core.scenario import Scenario, run
from test_nodes_live import Probe, start_node, stop

# GearState field -> core.scenario series
FIELDS = {'lateral_deflection': 'y', 'yaw_angle': 'theta', 'roll_angle': 'alpha', 'tire_lateral_deflection': 'Delta',
          'tire_twist': 'psi', 'lateral_velocity': 'y_dot', 'yaw_rate': 'theta_dot', 'roll_rate': 'alpha_dot',
          'lateral_acceleration': 'lateral_acceleration', 'hub_lateral_acceleration': 'hub_lateral_acceleration',
          'torsional_moment': 'torsional_moment', 'tire_side_force': 'side_force', 'vertical_load': 'vertical_load',
          'speed': 'speed', 'distance': 'distance'}


@pytest.fixture
def deep_probe():
    p = Probe(depth=1000)
    try:
        yield p
    finally:
        p.close()


def tails(procs):
    """The end of each node's log, for an assertion message."""
    return '\n'.join(f'--- {p.args[2]} (exit {p.returncode}):\n{p.log_path.read_text()[-2000:]}' for p in procs)


def lockstep_nodes(tmp_path, ramp, gear=None, runway=None):
    gear = {'clock_mode': 'lockstep', 'dt': 0.001, 'publish_every': 1, 'min_subscribers': 1, **(gear or {})}
    runway = {'clock_mode': 'lockstep', 'use_sim_time': 'true', **(runway or {})}
    return [start_node('gear_dynamics', tmp_path, **gear),
            start_node('runway', tmp_path, **runway),
            start_node('speed_ramp', tmp_path, use_sim_time='true', **ramp)]


@pytest.mark.timeout(90)
def test_lockstep_run_equals_the_offline_core(tmp_path, deep_probe, repo_root):
    # a ramp with both breakpoints off the publish grid, on a seeded smooth runway
    ramp = dict(start_speed=5.0, end_speed=15.0, rate=10.0, hold_before=0.3)
    steps, every = 1500, 5
    procs = lockstep_nodes(tmp_path, ramp, gear=dict(publish_every=every),
                           runway=dict(runway_class='smooth-correlated', seed=7))
    try:
        done = deep_probe.spin_until(lambda: deep_probe.states and deep_probe.states[-1][1].step >= steps, 60, procs)
    finally:
        codes = stop(procs)
    assert done, f'lockstep run did not reach step {steps}: {[s.step for _, s in deep_probe.states[-3:]]}'
    assert codes == [0, 0, 0], tails(procs)
    states = {s.step: s for _, s in deep_probe.states if s.step <= steps}
    assert sorted(states) == list(range(0, steps + 1, every)), 'every published state arrives, in order, once'

    pset = parameters.load(repo_root / 'config' / 'baseline.yaml')
    runway = RunwayRealisation.from_seed(psd_for_class('smooth-correlated', pset.runway.omega_o), pset.runway.S_y, 7)
    offline = run(Scenario(model=GearModel(pset.gear), ramp=SpeedRamp(**ramp), duration=steps * 0.001, dt=0.001,
                           runway=runway, nose_load=pset.runway.N_ng)).series
    index = np.arange(0, steps + 1, every)
    worst = {}
    for field, series in FIELDS.items():
        live = np.array([getattr(states[k], field) for k in index])
        ref = offline[series][index]
        scale = np.max(np.abs(ref))
        assert scale > 0, field
        worst[field] = float(np.max(np.abs(live - ref)) / scale)
    print('lockstep vs offline, max relative difference:', max(worst.values()))
    assert max(worst.values()) < 1e-9, worst
    assert float(np.max(np.abs(offline['theta']))) > 1e-5  # the runway really excited the gear
