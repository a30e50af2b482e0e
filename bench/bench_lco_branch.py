"""Free-play limit-cycle continuation benchmark (issue 17): branches of 100 points, side by side.

Times `lco_branches` (seeding + pseudo-arclength continuation + Floquet multipliers, everything the
`nlg-analyze lco-branch` command computes except the JSON and the PNG) on:
  baseline        Table 1, 10-300 km/h, the default budget of 100 points a branch
  100-point       Table 1, 10-300 km/h with a budget of 250, so that one branch spends 100 points or more
  zeta_theta 5 %  two branches (a stable and an unstable one), 40-600 km/h
and, beside them, the cost of one exact return map (one period of the piecewise flow with its
monodromy) and of one fixed-speed shooting, and a DOP853 run (reference.py) of the same 100 periods
the 100-point branch integrates at least once (one period a point), so that the exact flow's cost
can be read against a conventional integrator's. The issue's bar: a 100-point branch in under 30 s.
"""

from __future__ import annotations

import time

import numpy as np

from nlg_sim_pkg.config_files import config_file
from nlg_sim_pkg.core import parameters
from nlg_sim_pkg.core.affine_flow import FreePlayFlow
from nlg_sim_pkg.core.describing_function import limit_cycle
from nlg_sim_pkg.core.gear_model import GearModel, Torsion
from nlg_sim_pkg.core.lco_branch import lco_branches
from nlg_sim_pkg.core.parameter_axis import ParameterAxis
from nlg_sim_pkg.core.periodic_orbit import harmonic_guess, return_map, shoot
from nlg_sim_pkg.core.reference import reference_solution
from nlg_sim_pkg.core.simulation import StepInputs

KMH = 1 / 3.6


def timed(label: str, run, repeats: int = 1):
    start = time.perf_counter()
    for _ in range(repeats):
        out = run()
    elapsed = (time.perf_counter() - start) / repeats
    return label, elapsed, out


def main() -> None:
    document = parameters.read_document(config_file("baseline.yaml"))
    baseline = GearModel(parameters.resolve(document).gear, torsion=Torsion.FREE_PLAY)
    damped = GearModel(ParameterAxis(document, "zeta_theta", "baseline").gear(0.05), torsion=Torsion.FREE_PLAY)
    gap = baseline.params.theta_fp

    flow = FreePlayFlow(baseline, 54 * KMH)
    estimate = limit_cycle(baseline, 54 * KMH)
    orbit = shoot(flow, harmonic_guess(flow, estimate.yaw_amplitude))
    rows = [timed("one return map (54 km/h, 4 switches)", lambda: return_map(flow, orbit.start), repeats=200),
            timed("one shooting from the describing function", lambda: shoot(flow, harmonic_guess(
                flow, estimate.yaw_amplitude)), repeats=20)]
    print(f"{'what':52s} {'time':>10s}")
    for label, seconds, _ in rows:
        print(f"{label:52s} {seconds * 1e3:8.2f} ms")

    cases = [("baseline, 10-300 km/h, budget 100", baseline, 10.0, 300.0, 100),
             ("baseline, 10-300 km/h, budget 250", baseline, 10.0, 300.0, 250),
             ("zeta_theta 5 %, 40-600 km/h, budget 100", damped, 40.0, 600.0, 100)]
    print(f"\n{'branches':44s} {'branches':>8s} {'points':>7s} {'largest':>8s} {'time':>8s} {'per point':>10s}")
    for label, model, low, high, budget in cases:
        _, seconds, branches = timed(label, lambda m=model, lo=low, hi=high, b=budget: lco_branches(
            m, lo * KMH, hi * KMH, max_points=b))
        sizes = [len(b.orbits) for b in branches]
        print(f"{label:44s} {len(branches):8d} {sum(sizes):7d} {max(sizes):8d} {seconds:7.2f}s "
              f"{seconds / sum(sizes) * 1e3:8.1f} ms")

    # the conventional alternative: 100 periods at 54 km/h by DOP853 with restarts at every contact
    z0 = orbit.start
    t = np.linspace(0.0, 100 * orbit.period, 20001)
    _, seconds, _ = timed("DOP853", lambda: reference_solution(baseline, t, lambda _t: StepInputs(speed=54 * KMH),
                                                                 z0, rtol=1e-9, atol=1e-13))
    _, exact, _ = timed("exact", lambda: [return_map(flow, z0) for _ in range(100)])
    print(f"\n100 periods at 54 km/h: DOP853 (rtol 1e-9) {seconds:.2f} s, exact return maps {exact:.2f} s "
          f"(ratio {seconds / exact:.0f}); cycle amplitude {orbit.theta_amplitude / gap:.4f} theta_fp")


if __name__ == "__main__":
    main()
