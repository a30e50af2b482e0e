"""Fig. 16-style sweep benchmark (issue 3): 3 runways x 301 speeds x 15 s, linear model.

Side by side in one run, same scenario, same accuracy (peaks within 0.1 % of DOP853):
  core    core.sweeps.linear_peak_sweep (exact modal stepping, batched), everything included
  C loop  a plain compiled loop of the same fixed-step update z <- Phi z + Gamma a (built here
          with gcc -O2), fed the same precomputed inputs (input generation NOT included)
  scipy   solve_ivp(DOP853) runs on a sample of speeds, scaled to the whole sweep
Prints both ratios and the single-run step cost. Free play: the batched free-play sweep is not
built yet; its line says so.
"""

from __future__ import annotations

import ctypes
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from nlg_sim_pkg.config_files import config_file
from nlg_sim_pkg.core import parameters
from nlg_sim_pkg.core.gear_model import GearModel
from nlg_sim_pkg.core.lti import ModalStepper
from nlg_sim_pkg.core.runway import RunwayRealisation, psd_for_class
from nlg_sim_pkg.core.simulation import GearSimulator, StepInputs
from nlg_sim_pkg.core.sweeps import linear_peak_sweep, refined_peak, roll_moment_input
from nlg_sim_pkg.core.track_grid import TrackGrid
from scipy.linalg import expm

RUNWAYS = ("smooth-correlated", "moderately-rough-correlated", "rough-correlated")
SPEEDS_KMH = np.linspace(0.0, 300.0, 301)
DURATION = 15.0
STEP = 5e-4  # core linear: exact steps + dense peak refinement, peaks within ~3e-5 of DOP853
C_STEP = 2e-4  # the C loop refines its peak with a parabola: ~2e-4 at this step (0.1 % needs <= ~3e-4)
FREE_PLAY_STEP = 2e-4  # core free play: exact piecewise steps, ~1e-5

C_SOURCE = r"""
/* z <- Phi z + G a_k ; y'' = c.z + d u ; peak |y''| over the run, refined by a parabola. */
#include <math.h>
double run(int steps, const double *phi, const double *gam, const double *c, double d,
           const double *u, const double *du, double h) {
  double z[8] = {0}, zn[8], peak = 0.0, y1 = 0.0, y2 = 0.0;
  for (int k = 0; k < steps; ++k) {
    double u0 = u[k], u1 = u[k + 1], d0 = du[k] * h, d1 = du[k + 1] * h;
    double a[4] = {u0, d0, 3 * (u1 - u0) - 2 * d0 - d1, 2 * (u0 - u1) + d0 + d1};
    for (int i = 0; i < 8; ++i) {
      double s = 0.0;
      for (int j = 0; j < 8; ++j) s += phi[8 * i + j] * z[j];
      for (int j = 0; j < 4; ++j) s += gam[4 * i + j] * a[j];
      zn[i] = s;
    }
    double y = d * u1;
    for (int i = 0; i < 8; ++i) { z[i] = zn[i]; y += c[i] * z[i]; }
    double a0 = fabs(y2), a1 = fabs(y1), a2 = fabs(y);
    if (a1 >= a0 && a1 >= a2 && a1 > peak) {          /* parabola through the top sample */
      double curv = a0 - 2 * a1 + a2, top = a1;
      if (curv < 0) top = a1 - (a2 - a0) * (a2 - a0) / (8 * curv);
      if (top > peak) peak = top;
    }
    if (a2 > peak) peak = a2;
    y2 = y1; y1 = y;
  }
  return peak;
}

/* free play: region chosen at each step start (no crossing-time refinement: a lower bound on
   the cost of the same piecewise update in C) */
double run_free_play(int steps, const double *phi, const double *gam, const double *force,
                     const double *c, const double *dd, double d, double fy, double gap, double moment,
                     const double *u, const double *du, double h) {
  double z[8] = {0}, zn[8], peak = 0.0;
  for (int k = 0; k < steps; ++k) {
    int r = fabs(z[1]) < gap ? 0 : 1;
    double sign = z[1] >= gap ? 1.0 : (z[1] <= -gap ? -1.0 : 0.0);
    double u0 = u[k], u1 = u[k + 1], d0 = du[k] * h, d1 = du[k + 1] * h;
    double a[4] = {u0, d0, 3 * (u1 - u0) - 2 * d0 - d1, 2 * (u0 - u1) + d0 + d1};
    for (int i = 0; i < 8; ++i) {
      double s = force[8 * r + i] * sign * moment;
      for (int j = 0; j < 8; ++j) s += phi[64 * r + 8 * i + j] * z[j];
      for (int j = 0; j < 4; ++j) s += gam[32 * r + 4 * i + j] * a[j];
      zn[i] = s;
    }
    r = fabs(zn[1]) < gap ? 0 : 1;
    sign = zn[1] >= gap ? 1.0 : (zn[1] <= -gap ? -1.0 : 0.0);
    double y = d * u1 + fy * sign * moment;
    for (int i = 0; i < 8; ++i) { z[i] = zn[i]; y += c[8 * r + i] * z[i]; }
    if (fabs(y) > peak) peak = fabs(y);
  }
  (void)dd;
  return peak;
}
"""


def build_c_loop(directory: Path) -> ctypes.CDLL:
    source, library = directory / "loop.c", directory / "loop.so"
    source.write_text(C_SOURCE)
    subprocess.run(["gcc", "-O2", "-shared", "-fPIC", str(source), "-o", str(library), "-lm"], check=True)
    lib = ctypes.CDLL(str(library))
    pointer = ctypes.POINTER(ctypes.c_double)
    lib.run.restype = ctypes.c_double
    lib.run.argtypes = [ctypes.c_int, pointer, pointer, pointer, ctypes.c_double, pointer, pointer, ctypes.c_double]
    lib.run_free_play.restype = ctypes.c_double
    lib.run_free_play.argtypes = [ctypes.c_int, pointer, pointer, pointer, pointer, pointer, ctypes.c_double,
                                  ctypes.c_double, ctypes.c_double, ctypes.c_double, pointer, pointer, ctypes.c_double]
    return lib


def real_discretisation(model: GearModel, speed: float, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    system = model.first_order(speed)
    a, e = system.state_matrix, system.force_matrix
    aug = np.zeros((12, 12))
    aug[:8, :8], aug[:8, 8] = a, -e[:, 2]
    aug[8, 9] = aug[9, 10] = aug[10, 11] = 1.0
    block = expm(aug * h)
    gamma = block[:8, 8:] * np.array([1.0, 1.0 / h, 2.0 / h**2, 6.0 / h**3])
    return block[:8, :8].copy(), gamma, a[3].copy(), float(-e[3, 2])


def free_play(ps: parameters.ParameterSet, runways: dict, grids: dict, speeds: np.ndarray, lib_path: None) -> None:
    """The same sweep with free play: core exact piecewise stepping vs a C loop of the region-per-step update."""
    from nlg_sim_pkg.core.gear_model import Torsion
    from nlg_sim_pkg.core.piecewise import FreePlayStepper
    from nlg_sim_pkg.core.sweeps import free_play_peak_sweep

    model = GearModel(ps.gear, torsion=Torsion.FREE_PLAY)
    start = time.perf_counter()
    sweep = free_play_peak_sweep(model, speeds, runways, DURATION, step=FREE_PLAY_STEP)
    core_time = time.perf_counter() - start
    steps = int(round(DURATION / FREE_PLAY_STEP))
    stepper = FreePlayStepper.build(model, speeds, 1, FREE_PLAY_STEP)
    t = np.arange(steps + 1) * FREE_PLAY_STEP
    pointer = ctypes.POINTER(ctypes.c_double)
    c_time = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        lib = build_c_loop(Path(tmp))
        for s, speed in enumerate(speeds):
            tables = [np.ascontiguousarray(a) for a in (stepper.transition[s], stepper.input_gain[s], stepper.force_gain[s],
                                                         stepper.rate_row[s])]
            for name in RUNWAYS:
                u, du = roll_moment_input(grids[name], speed * t, np.full_like(t, speed), ps.gear.K_alpha, ps.runway.S_y)
                u, du = np.ascontiguousarray(u), np.ascontiguousarray(du)
                begin = time.perf_counter()
                lib.run_free_play(steps, *(a.ctypes.data_as(pointer) for a in tables), tables[3].ctypes.data_as(pointer),
                                  float(stepper.input_row[s]), float(stepper.force_row[s]), stepper.gap, stepper.moment,
                                  u.ctypes.data_as(pointer), du.ctypes.data_as(pointer), FREE_PLAY_STEP)
                c_time += time.perf_counter() - begin
    print(f"  free play, core exact piecewise sweep at {FREE_PLAY_STEP:g} s: {core_time:8.2f} s "
          f"({np.count_nonzero(sweep.diverged)} runs diverged)")
    print(f"  free play, C loop of the region-per-step update (no crossing refinement, a lower bound): {c_time:8.2f} s")
    print(f"  free play ratio core / C loop: {core_time / c_time:6.2f} (goal: within 3)")


def main() -> None:
    ps = parameters.load(config_file("baseline.yaml"))
    model = GearModel(ps.gear)
    runways = {n: RunwayRealisation.from_seed(psd_for_class(n, ps.runway.omega_o), ps.runway.S_y, seed=1) for n in RUNWAYS}
    speeds = SPEEDS_KMH / 3.6
    steps = int(round(DURATION / STEP))
    print(f"bench_sweep: {len(RUNWAYS)} runways x {speeds.size} speeds x {DURATION:g} s, step {STEP:g} s, "
          f"{len(RUNWAYS) * speeds.size * steps:.3g} system-steps")

    t0 = time.perf_counter()
    sweep = linear_peak_sweep(model, speeds, runways, DURATION, step=STEP)
    core_time = time.perf_counter() - t0
    print(f"  core linear sweep (all included):       {core_time:8.2f} s")

    # C loop on the same update, inputs precomputed per system (excluded from its time)
    length = speeds.max() * DURATION
    grids = {n: (TrackGrid.sample(r.left, length, ps.runway.omega_o), TrackGrid.sample(r.right, length, ps.runway.omega_o))
             for n, r in runways.items()}
    c_steps = int(round(DURATION / C_STEP))
    t = np.arange(c_steps + 1) * C_STEP
    pointer = ctypes.POINTER(ctypes.c_double)
    with tempfile.TemporaryDirectory() as tmp:
        lib = build_c_loop(Path(tmp))
        c_time = 0.0
        c_peaks = np.zeros((len(RUNWAYS), speeds.size))
        for s, speed in enumerate(speeds):
            phi, gamma, c_row, d = real_discretisation(model, float(speed), C_STEP)
            for r, name in enumerate(RUNWAYS):
                u, du = roll_moment_input(grids[name], speed * t, np.full_like(t, speed), ps.gear.K_alpha, ps.runway.S_y)
                args = [np.ascontiguousarray(a, dtype=float) for a in (phi, gamma, c_row, u, du)]
                start = time.perf_counter()
                c_peaks[r, s] = lib.run(c_steps, args[0].ctypes.data_as(pointer), args[1].ctypes.data_as(pointer),
                                        args[2].ctypes.data_as(pointer), d, args[3].ctypes.data_as(pointer),
                                        args[4].ctypes.data_as(pointer), C_STEP)
                c_time += time.perf_counter() - start
    agreement = np.max(np.abs(c_peaks / sweep.peak_lateral_acceleration - 1))
    print(f"  plain C loop, same update at {C_STEP:g} s (inputs given): {c_time:8.2f} s   "
          f"(peaks agree with the core to {agreement:.1e})")

    # scipy solve_ivp on a sample of speeds, scaled to the whole sweep
    sample_speeds = speeds[[60, 150, 280]]
    sample_duration = 1.0
    grid = grids[RUNWAYS[0]]
    start = time.perf_counter()
    for speed in sample_speeds:
        system = model.first_order(float(speed))
        a, b = system.state_matrix, -system.force_matrix[:, 2]

        def rate(time_s: float, z: np.ndarray, speed: float = float(speed)) -> np.ndarray:
            u, _ = roll_moment_input(grid, np.array([speed * time_s]), np.array([speed]), ps.gear.K_alpha, ps.runway.S_y)
            return a @ z + b * u[0]

        solve_ivp(rate, (0.0, sample_duration), np.zeros(8), method="DOP853", rtol=1e-8, atol=1e-12,
                  t_eval=np.arange(0, sample_duration, STEP))
    scipy_sample = time.perf_counter() - start
    scipy_time = scipy_sample * (len(RUNWAYS) * speeds.size / sample_speeds.size) * (DURATION / sample_duration)
    print(f"  scipy solve_ivp DOP853 (scaled from {sample_speeds.size} x {sample_duration:g} s): {scipy_time:8.1f} s")
    print(f"  ratio C loop / core: {c_time / core_time:6.2f}   ratio scipy / core: {scipy_time / core_time:8.1f}")

    # single-run step costs
    stepper = ModalStepper.build(model, speeds[:1], STEP)
    per_system_step = core_time / (len(RUNWAYS) * speeds.size * steps) * 1e9
    sim = GearSimulator(model, 1e-3, initial_inputs=StepInputs(speed=30.0))
    n = 20000
    start = time.perf_counter()
    for _ in range(n):
        sim.step(StepInputs(speed=30.0, roll_moment=10.0))
    newmark_us = (time.perf_counter() - start) / n * 1e6
    print(f"  step cost: core sweep {per_system_step:.0f} ns per system-step (batched, modes {stepper.poles.shape[1]}); "
          f"C loop {c_time / (len(RUNWAYS) * speeds.size * c_steps) * 1e9:.0f} ns; "
          f"GearSimulator (Newmark, one run, the node's stepper) {newmark_us:.1f} us per step")
    free_play(ps, runways, grids, speeds, lib_path=None)
    sys.stdout.flush()


if __name__ == "__main__":
    main()
