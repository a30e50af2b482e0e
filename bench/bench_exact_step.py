"""Cost of one GearSimulator step: exact stepping (the default) against Newmark-beta, side by side.

Four cases per torsion law, each a run of STEPS steps on one process: constant inputs (the exact
stepper's matrices are cached: one entry), and a vertical load N' that changes every step (as with the
runway's F_zex fed back, or a speed ramp: a new 10 x 10 matrix exponential every step). Prints us per step,
the ratio exact / newmark, and the machine's load.

Run: ``.venv/bin/python bench/bench_exact_step.py``.
"""
from __future__ import annotations

import os
import time

import numpy as np

from nlg_sim_pkg.config_files import config_file
from nlg_sim_pkg.core import parameters
from nlg_sim_pkg.core.gear_model import GearModel
from nlg_sim_pkg.core.simulation import GearSimulator, StepInputs

STEPS = 3000


def cost(model: GearModel, integrator: str, varying: bool) -> float:
    z0 = np.zeros(8)
    z0[1] = 2e-3  # free play: crossing the gap
    sim = GearSimulator(model, 1e-3, initial_state=z0, initial_inputs=StepInputs(speed=30.0), integrator=integrator)
    rng = np.random.default_rng(1)
    loads = rng.normal(0.0, 500.0, STEPS) if varying else np.zeros(STEPS)
    inputs = [StepInputs(speed=30.0, roll_moment=10.0, vertical_force=float(f)) for f in loads]
    start = time.perf_counter()
    for u in inputs:
        sim.step(u)
    return (time.perf_counter() - start) / STEPS * 1e6


def main() -> None:
    gear = parameters.load(config_file("baseline.yaml")).gear
    print(f"bench_exact_step: load average before {os.getloadavg()[0]:.2f} (2 cores, shared)")
    for torsion in ("linear", "free-play"):
        model = GearModel(gear, torsion=torsion)
        for varying in (False, True):
            newmark, exact = cost(model, "newmark", varying), cost(model, "exact", varying)
            case = "N' changing every step" if varying else "constant inputs (cached)"
            print(f"  {torsion:9s} {case:26s}: newmark {newmark:7.1f} us, exact {exact:7.1f} us per step, "
                  f"exact / newmark {exact / newmark:5.2f}")
    print(f"bench_exact_step: load average after {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
