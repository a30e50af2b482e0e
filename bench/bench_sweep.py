"""Fig. 16-style sweep benchmark (issue 3): 3 runways x 301 speeds x 15 s, linear and free play.

Side by side in one run, on the same scenario, compared at EQUAL ACCURACY:
  core    core.sweeps (exact modal filters / exact piecewise stepping), everything included
  C loop  a plain compiled loop of the same fixed-step update z <- Phi z + Gamma a (gcc -O2), fed
          precomputed inputs (input generation NOT included in its time); peak by a parabola
          through the top sample (linear), or the largest sample (free play: the region is chosen
          per step, no crossing refinement: a lower bound on the cost of that update in C)
  scipy   solve_ivp(DOP853) runs on a sample of speeds, scaled to the whole sweep
Issue 16 goals first (--goals-only stops after them), each sweep through the CLI as a user runs it
(`nlg-analyze sweep ... --json` in a fresh process, start-up included), side by side:
  free play vs linear    `--model free-play` at most 2x `--model linear` (the exact piecewise
                         stepping compiled: core/free_play_kernel.py)
  linear vs ZOH C loop   `--model linear` at most 0.5x a plain C loop of the zero-order-hold update
                         z <- Phi z + Gamma u_k at 0.1 ms (gcc -O3 -march=native, built here; its
                         time only: inputs precomputed), whose peak error is printed beside it; it is
                         0.9 % there, not within 0.1 %, so the ratio is printed again against the same
                         loop at its coarsest step within 0.1 % (ZOH_LADDER, halving from 0.1 ms: the
                         comparison at equal accuracy, which the issue's "the step at which such a loop's
                         peaks come within 0.1 %" asked for; bench/README.md gives both)
with the load average before and after. Then the equal-accuracy comparison:
Accuracy is the largest relative peak difference over all 903 runs against a reference run of
the core at a finer step (exact stepping converges to the model; the core itself is checked
against DOP853 in tests/unit/test_sweeps.py). Each implementation runs on a ladder of steps,
coarsest first; the ratio is taken at equal accuracy: each at its coarsest step within the
issue's 0.1 %. The ratio at the C loop's coarsest step, whatever its accuracy, is printed too.
"""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import io
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from nlg_sim_pkg.config_files import config_file
from nlg_sim_pkg.core import free_play_kernel, linear_kernel, parameters
from nlg_sim_pkg.core.gear_model import Y_DOT, GearModel, Torsion
from nlg_sim_pkg.core.roll_moment_grid import RollMomentGrid
from nlg_sim_pkg.core.runway import RunwayRealisation, psd_for_class
from nlg_sim_pkg.core.simulation import GearSimulator, StepInputs
from nlg_sim_pkg.core.sweeps import SettledStart, free_play_peak_sweep, linear_peak_sweep

RUNWAYS = ("smooth-correlated", "moderately-rough-correlated", "rough-correlated")
SPEEDS_KMH = np.linspace(0.0, 300.0, 301)
DURATION = 15.0
STEP = 5e-4  # the core's default step (exact stepping: it sets the resolution only)
LINEAR_STEPS = (1e-3, 5e-4)  # the core's linear ladder, coarsest first
ACCURACY = 1e-3  # the bound on peaks
C_STEPS = (2e-4, 1e-4, 5e-5, 2.5e-5, 1.25e-5, 6.25e-6)
FREE_PLAY_STEPS = (1e-3, 5e-4)  # the core's free-play ladder, coarsest first
PREDICTABLE_WINDOW = 0.5  # s: free-play accuracy is measured on the first half second (chaos, see below)

C_SOURCE = r"""
#include <math.h>
/* the running peak of |y''| with the newest sample y (y1, y2: the two before it; k: the step just taken):
   raised by a parabola through a top sample at y1, then by y itself */
static double track_peak(int k, double peak, double y2, double y1, double y) {
  double a0 = fabs(y2), a1 = fabs(y1), a2 = fabs(y);
  if (k > 0 && a1 >= a0 && a1 >= a2 && a1 >= peak) {   /* parabola through the running top sample */
    double curv = a0 - 2 * a1 + a2, top = a1;
    if (curv < 0) top = a1 - (a2 - a0) * (a2 - a0) / (8 * curv);
    if (top > peak) peak = top;
  }
  return a2 > peak ? a2 : peak;
}

/* z <- Phi z + G a_k ; y'' = c.z + d u ; peak |y''| over the run, refined by a parabola. */
double run(int steps, const double *phi, const double *gam, const double *c, double d,
           const double *u, const double *du, double h) {
  double z[8] = {0}, zn[8], peak = fabs(d * u[0]), y1 = d * u[0], y2 = 0.0;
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
    peak = track_peak(k, peak, y2, y1, y);
    y2 = y1; y1 = y;
  }
  return peak;
}

/* zero-order hold: u held over the step, z <- Phi z + Gamma u_k; peak as in run() */
double run_zoh(int steps, const double *phi, const double *gam, const double *c, double d, const double *u) {
  double z[8] = {0}, zn[8], peak = fabs(d * u[0]), y1 = d * u[0], y2 = 0.0;
  for (int k = 0; k < steps; ++k) {
    for (int i = 0; i < 8; ++i) {
      double s = gam[i] * u[k];
      for (int j = 0; j < 8; ++j) s += phi[8 * i + j] * z[j];
      zn[i] = s;
    }
    double y = d * u[k + 1];
    for (int i = 0; i < 8; ++i) { z[i] = zn[i]; y += c[i] * z[i]; }
    peak = track_peak(k, peak, y2, y1, y);
    y2 = y1; y1 = y;
  }
  return peak;
}

/* free play: region chosen at each step start from theta (no crossing-time refinement) */
double run_free_play(int steps, const double *phi, const double *gam, const double *force,
                     const double *c, double d, double fy, double gap, double moment,
                     const double *u, const double *du, double h) {
  double z[8] = {0}, zn[8], peak = fabs(d * u[0]);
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
  return peak;
}
"""

POINTER = ctypes.POINTER(ctypes.c_double)


def build_c_loop(directory: Path, flags: tuple[str, ...] = ("-O2",)) -> ctypes.CDLL:
    name = "loop" + "".join(flags).replace("-", "_").replace("=", "_")
    source, library = directory / f"{name}.c", directory / f"{name}.so"
    source.write_text(C_SOURCE)
    subprocess.run(["gcc", *flags, "-shared", "-fPIC", str(source), "-o", str(library), "-lm"], check=True)
    lib = ctypes.CDLL(str(library))
    lib.run_zoh.restype = ctypes.c_double
    lib.run_zoh.argtypes = [ctypes.c_int, POINTER, POINTER, POINTER, ctypes.c_double, POINTER]
    lib.run.restype = ctypes.c_double
    lib.run.argtypes = [ctypes.c_int, POINTER, POINTER, POINTER, ctypes.c_double, POINTER, POINTER, ctypes.c_double]
    lib.run_free_play.restype = ctypes.c_double
    lib.run_free_play.argtypes = [ctypes.c_int, POINTER, POINTER, POINTER, POINTER, ctypes.c_double, ctypes.c_double,
                                  ctypes.c_double, ctypes.c_double, POINTER, POINTER, ctypes.c_double]
    return lib


def discretisation(model: GearModel, speed: float, h: float) -> dict[str, np.ndarray | float]:
    """Phi, Gamma (Hermite coefficients), free-play torque gain, y'' row: the exact real step."""
    system = model.first_order(speed)
    a, e = system.state_matrix, system.force_matrix
    aug = np.zeros((13, 13))
    aug[:8, :8], aug[:8, 8], aug[:8, 12] = a, -e[:, 2], e[:, 1]
    aug[8, 9] = aug[9, 10] = aug[10, 11] = 1.0
    block = expm(aug * h)
    return {"phi": block[:8, :8].copy(), "gamma": block[:8, 8:12] * np.array([1.0, 1.0 / h, 2.0 / h**2, 6.0 / h**3]),
            "force": block[:8, 12].copy(), "row": a[Y_DOT].copy(), "d": float(-e[Y_DOT, 2]), "fy": float(e[Y_DOT, 1])}


def c_args(keep: list, *arrays: np.ndarray) -> list:
    """ctypes pointers to contiguous copies of arrays; the copies are kept alive in `keep`."""
    contiguous = [np.ascontiguousarray(x, dtype=float) for x in arrays]
    keep.extend(contiguous)
    return [x.ctypes.data_as(POINTER) for x in contiguous]


def c_sweep(lib: ctypes.CDLL, ps: parameters.ParameterSet, tables: dict[str, RollMomentGrid], speeds: np.ndarray,
            h: float, free_play: bool, duration: float = DURATION, hold: bool = False,
            clock: Callable[[], float | np.ndarray] = time.perf_counter) -> tuple[Any, np.ndarray]:
    """Time (C loop only, by `clock`: a float, or an array of several clocks) and peaks of the C loop at
    step h over the whole sweep (hold: the zero-order-hold update, linear)."""
    steps = int(round(duration / h))
    t = np.arange(steps + 1) * h
    peaks = np.zeros((len(RUNWAYS), speeds.size))
    elapsed: Any = 0.0
    kinds = (GearModel(ps.gear, torsion=Torsion.IN_GAP), GearModel(ps.gear)) if free_play else (GearModel(ps.gear),)
    for s, speed in enumerate(speeds):
        parts = [discretisation(m, float(speed), h) for m in kinds]
        for r, name in enumerate(RUNWAYS):
            keep: list = []  # the arrays must outlive the call
            u, du = tables[name].roll_input(speed * t, float(speed))
            if free_play:
                tables_c = c_args(keep, *(np.stack([p[k] for p in parts]) for k in ("phi", "gamma", "force", "row")))
                inputs = c_args(keep, u, du)
                begin = clock()
                peaks[r, s] = lib.run_free_play(steps, *tables_c, parts[0]["d"], parts[0]["fy"], ps.gear.theta_fp,
                                                ps.gear.K_theta * ps.gear.theta_fp, *inputs, h)
            elif hold:  # Gamma of a held input: the gain of the Hermite constant term, int_0^h e^{As} ds b
                tables_c = c_args(keep, parts[0]["phi"], parts[0]["gamma"][:, 0], parts[0]["row"])
                inputs = c_args(keep, u)
                begin = clock()
                peaks[r, s] = lib.run_zoh(steps, *tables_c, parts[0]["d"], *inputs)
            else:
                tables_c = c_args(keep, parts[0]["phi"], parts[0]["gamma"], parts[0]["row"])
                inputs = c_args(keep, u, du)
                begin = clock()
                peaks[r, s] = lib.run(steps, *tables_c, parts[0]["d"], *inputs, h)
            elapsed += clock() - begin
    return elapsed, peaks


def error(peaks: np.ndarray, reference: np.ndarray, mask: np.ndarray | None = None) -> float:
    """Largest relative peak difference (over the runs in mask, all by default)."""
    difference = np.abs(peaks / reference - 1)
    return float(np.max(difference if mask is None else difference[mask]))


def coarsest(runs: list[tuple[float, float, float]], bound: float) -> tuple[float, float, float] | None:
    """The first (coarsest) (step, time, error) of runs whose error is within bound."""
    return next((run for run in runs if run[2] <= bound), None)


def compare(label: str, core_runs: list[tuple[float, float, float]], c_runs: list[tuple[float, float, float]]) -> None:
    """Print every run and the ratio C / core at equal accuracy: at the issue's 0.1 % bar (each at its
    coarsest step within it) and at the core's own accuracy (the C loop's coarsest step as accurate)."""
    for name, runs in (("core", core_runs), ("C loop", c_runs)):
        for h, elapsed, err in runs:
            print(f"  {label}, {name} at {h:g} s: {elapsed:7.2f} s, peak error {err:.1e}")
    core = coarsest(core_runs, ACCURACY)
    if core is None:
        print(f"  {label}: the core does not reach {ACCURACY:.0e} on its step ladder")
        return
    for bar, what in ((ACCURACY, f"the issue's {ACCURACY:.0e}"), (core[2], f"the core's own {core[2]:.1e}")):
        c = coarsest(c_runs, bar)
        if c is None:
            h, elapsed, err = c_runs[-1]
            print(f"  {label}, equal accuracy at {what}: the C loop does not reach it by {h:g} s (error {err:.1e}); "
                  f"ratio C loop / core > {elapsed / core[1]:.2f} (its time there is a lower bound)")
        else:
            print(f"  {label}, equal accuracy at {what}: core at {core[0]:g} s, C loop at {c[0]:g} s: "
                  f"ratio C loop / core {c[1] / core[1]:.2f}  (> 1: the core is faster)")
    print(f"  {label}: ratio C loop at {c_runs[0][0]:g} s / core at {core[0]:g} s, whatever their accuracy: "
          f"{c_runs[0][1] / core[1]:.2f}")


ZOH_STEP = 1e-4  # the C loop step
#: the ZOH loop's steps, coarsest first, down to its first within ACCURACY (the step the issue's goal meant:
#: "at 0.1 ms, the step at which such a loop's peaks come within 0.1 %"; holding u over a step delays it by
#: h/2, so the error falls about as h (9.0e-3 at 0.1 ms, 1.1e-3 at 12.5 us) and 0.1 ms is not that step: both
#: ratios are printed). 10 us sits between 12.5 and 6.25 us so that the loop is not charged twice its cost
ZOH_LADDER = (1e-4, 5e-5, 2.5e-5, 1.25e-5, 1e-5, 6.25e-6)
CLI_LINEAR_GOAL, CLI_FREE_PLAY_GOAL = 0.5, 2.0  # linear / ZOH C loop, free play / linear (issue 16)


def both_clocks() -> np.ndarray:
    """(wall, process CPU) seconds: one C-loop run timed by both."""
    return np.array([time.perf_counter(), time.process_time()])


def load() -> str:
    return "load average " + "/".join(f"{x:.2f}" for x in os.getloadavg()) + f" ({os.cpu_count()} cores)"


def children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def cli_arguments(model: str) -> list[str]:
    """`nlg-analyze sweep` on the bench's scenario (after the program name)."""
    return ["sweep", "--runways", ",".join(RUNWAYS), "--seed", "1", "--speeds-kmh-range",
            f"{SPEEDS_KMH[0]:g},{SPEEDS_KMH[-1]:g},{SPEEDS_KMH.size}", "--duration", f"{DURATION:g}", "--model", model,
            "--json"]


def cli_sweep(model: str) -> tuple[float, float, np.ndarray]:
    """Wall time, CPU time and peaks (R, S) of `nlg-analyze sweep` on the bench's scenario, a fresh process."""
    command = [str(Path(sys.executable).with_name("nlg-analyze")), *cli_arguments(model)]
    begin, cpu = time.perf_counter(), children_cpu()
    result = subprocess.run(command, capture_output=True, text=True, check=True)
    elapsed, cpu = time.perf_counter() - begin, children_cpu() - cpu
    return elapsed, cpu, np.array(json.loads(result.stdout)["peak_lateral_acceleration_mps2"], dtype=float)


#: the method that runs a model's C pass (one call per speed, linear; per run, free play)
C_PASS = {"linear": (linear_kernel.SpeedKernel, "run"), "free-play": (free_play_kernel.CompiledKernel, "run")}


@contextlib.contextmanager
def timed_method(owner: type, name: str, spent: list[float]):
    """Adds the process CPU time of every call of owner.name to spent[0] while inside; the method restored after."""
    method = getattr(owner, name)

    def timed(*args: Any, **kwargs: Any) -> Any:
        begin = time.process_time()
        try:
            return method(*args, **kwargs)
        finally:
            spent[0] += time.process_time() - begin

    setattr(owner, name, timed)
    try:
        yield
    finally:
        setattr(owner, name, method)


def in_process_split(model: str) -> tuple[float, float]:
    """(C pass, whole command) process CPU seconds of the CLI sweep of `model` run in this process (the modules
    already imported: start-up apart): where the time of the goal's sweeps goes beside the start-up."""
    from nlg_sim_pkg.core import coupled_sweep  # noqa: F401  (the command's lazy imports: start-up, not the sweep's)
    from nlg_sim_pkg.tools import analyze

    spent = [0.0]
    with timed_method(*C_PASS[model], spent), contextlib.redirect_stdout(io.StringIO()):
        begin = time.process_time()
        if analyze.main(cli_arguments(model)) != 0:
            raise RuntimeError(f"nlg-analyze {' '.join(cli_arguments(model))} failed")
        whole = time.process_time() - begin
    return spent[0], whole


def goals(ps: parameters.ParameterSet, runways: dict[str, RunwayRealisation], tables: dict[str, RollMomentGrid],
          speeds: np.ndarray, rounds: int) -> None:
    """Issue 16: free play vs linear and linear vs the ZOH C loop, each sweep through the CLI. The ZOH loop
    at 0.1 ms (the goal's step) and at its coarsest step within ACCURACY (equal accuracy), both printed."""
    model = GearModel(ps.gear)
    fine = LINEAR_STEPS[-1] / 4
    # the C loops start at rest with the whole-run peak; the CLI with its default settled start
    reference = linear_peak_sweep(model, speeds, runways, DURATION, step=fine).peak_lateral_acceleration
    settled = linear_peak_sweep(model, speeds, runways, DURATION, step=fine,
                                settling=SettledStart.default_for(DURATION)).peak_lateral_acceleration
    with tempfile.TemporaryDirectory() as tmp:
        native = build_c_loop(Path(tmp), ("-O3", "-march=native"))
        print(f"  goals: {rounds} round(s) of linear CLI, free-play CLI, ZOH C loop at {ZOH_STEP:g} s; {load()} before")
        times: dict[str, list[tuple[float, float]]] = {"linear": [], "free-play": [], "C": []}  # (wall, CPU) s
        for _ in range(rounds):
            for name in ("linear", "free-play"):
                elapsed, cpu, peaks = cli_sweep(name)
                times[name].append((elapsed, cpu))
                what = (f"peak error {error(peaks, settled):.1e} (against the core at {fine:g} s, settled start)"
                        if name == "linear" else f"{np.count_nonzero(~np.isfinite(peaks))} runs diverged")
                print(f"  {name} CLI {elapsed:6.2f} s wall, {cpu:6.2f} s CPU, {what}")
            clocks, peaks = c_sweep(native, ps, tables, speeds, ZOH_STEP, free_play=False, hold=True, clock=both_clocks)
            times["C"].append((float(clocks[0]), float(clocks[1])))
            zoh_error = error(peaks, reference)
            print(f"  ZOH C loop (-O3 -march=native) at {ZOH_STEP:g} s {clocks[0]:6.2f} s wall, {clocks[1]:6.2f} s CPU "
                  f"(loop only), peak error {zoh_error:.1e}")
        # the ZOH loop's coarsest step within ACCURACY (one run each, down the ladder)
        within = (ZOH_STEP, min(times["C"]), zoh_error) if zoh_error <= ACCURACY else None
        for h in ZOH_LADDER[1:]:
            if within is not None:
                break
            clocks, peaks = c_sweep(native, ps, tables, speeds, h, free_play=False, hold=True, clock=both_clocks)
            err = error(peaks, reference)
            print(f"  ZOH C loop at {h:g} s {clocks[0]:6.2f} s wall, {clocks[1]:6.2f} s CPU, peak error {err:.1e}")
            if err <= ACCURACY:
                within = (h, (float(clocks[0]), float(clocks[1])), err)
    for index, clock in ((0, "wall"), (1, "CPU")):  # CPU time: the robust figure on a shared machine
        best = {k: min(run[index] for run in v) for k, v in times.items()}
        print(f"  goal free play / linear (CLI, {clock}, best of {rounds}): {best['free-play'] / best['linear']:.2f} "
              f"(goal <= {CLI_FREE_PLAY_GOAL:g}); linear CLI / ZOH C loop at {ZOH_STEP:g} s (error {zoh_error:.1e}): "
              f"{best['linear'] / best['C']:.2f} (goal <= {CLI_LINEAR_GOAL:g})")
        if within is None:
            print(f"  linear CLI / ZOH C loop at equal accuracy ({clock}): the loop does not reach {ACCURACY:.0e} by "
                  f"{ZOH_LADDER[-1]:g} s")
        else:
            print(f"  linear CLI / ZOH C loop at equal accuracy ({clock}; the loop at {within[0]:g} s, its coarsest "
                  f"step within {ACCURACY:.0e}: error {within[2]:.1e}): {best['linear'] / within[1][index]:.2f} "
                  f"(goal <= {CLI_LINEAR_GOAL:g})")
    start, cpu = time.perf_counter(), children_cpu()
    subprocess.run([str(Path(sys.executable).with_name("nlg-analyze")), "--help"], capture_output=True, check=True)
    print(f"  CLI start-up (nlg-analyze --help): {time.perf_counter() - start:.2f} s wall, {children_cpu() - cpu:.2f} s "
          f"CPU; {load()} after")
    # the split of each sweep (one run each, in this process): its C pass, the rest of the command (tables, the
    # steppers' build, Python), beside the start-up above; the goal's figures are the fresh processes' above
    for name in C_PASS:
        c_pass, whole = in_process_split(name)
        print(f"  split, {name} sweep in process: C pass {c_pass:.2f} s CPU, the rest {whole - c_pass:.2f} s CPU "
              "(tables, stepper build, Python; start-up apart)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--goals-only", action="store_true", help="stop after the issue-16 goals")
    parser.add_argument("--rounds", type=int, default=1, help="rounds of the goal runs (best of them is taken)")
    options = parser.parse_args()
    ps = parameters.load(config_file("baseline.yaml"))
    model = GearModel(ps.gear)
    runways = {n: RunwayRealisation.from_seed(psd_for_class(n, ps.runway.omega_o), ps.runway.S_y, seed=1) for n in RUNWAYS}
    speeds = SPEEDS_KMH / 3.6
    steps = int(round(DURATION / STEP))  # for the per-step cost at the default step
    systems = len(RUNWAYS) * speeds.size
    print(f"bench_sweep: {len(RUNWAYS)} runways x {speeds.size} speeds x {DURATION:g} s, core step {STEP:g} s, "
          f"{systems * steps:.3g} system-steps")
    tables = {n: RollMomentGrid.build(r, speeds.max() * DURATION, ps.gear.K_alpha) for n, r in runways.items()}
    goals(ps, runways, tables, speeds, options.rounds)
    if options.goals_only:
        return

    # --- linear ---------------------------------------------------------------------------
    reference = linear_peak_sweep(model, speeds, runways, DURATION, step=LINEAR_STEPS[-1] / 4).peak_lateral_acceleration
    print(f"  linear reference: the core at {LINEAR_STEPS[-1] / 4:g} s")
    core_runs = []
    for h in LINEAR_STEPS:
        t0 = time.perf_counter()
        sweep = linear_peak_sweep(model, speeds, runways, DURATION, step=h)
        core_runs.append((h, time.perf_counter() - t0, error(sweep.peak_lateral_acceleration, reference)))
    core_time = core_runs[-1][1]
    with tempfile.TemporaryDirectory() as tmp:
        lib = build_c_loop(Path(tmp))
        target = min(ACCURACY, (coarsest(core_runs, ACCURACY) or core_runs[-1])[2])
        c_runs = []
        for h in C_STEPS:
            elapsed, peaks = c_sweep(lib, ps, tables, speeds, h, free_play=False)
            c_runs.append((h, elapsed, error(peaks, reference)))
            if c_runs[-1][2] <= target:
                break
        compare("linear", core_runs, c_runs)
        linear_c = c_runs

        # scipy solve_ivp on a sample of speeds, scaled to the whole sweep
        sample_speeds = speeds[[60, 150, 280]]
        sample_duration = 1.0
        table = tables[RUNWAYS[0]]
        start = time.perf_counter()
        for speed in sample_speeds:
            system = model.first_order(float(speed))
            a, b = system.state_matrix, -system.force_matrix[:, 2]

            def rate(time_s: float, z: np.ndarray, speed: float = float(speed), a: np.ndarray = a,
                     b: np.ndarray = b) -> np.ndarray:
                u, _ = table.roll_input(np.array([speed * time_s]), speed)
                return a @ z + b * u[0]

            solve_ivp(rate, (0.0, sample_duration), np.zeros(8), method="DOP853", rtol=1e-8, atol=1e-12,
                      t_eval=np.arange(0, sample_duration, STEP))
        scipy_time = (time.perf_counter() - start) * (systems / sample_speeds.size) * (DURATION / sample_duration)
        print(f"  linear, scipy solve_ivp DOP853 (scaled from {sample_speeds.size} x {sample_duration:g} s): "
              f"{scipy_time:8.1f} s; ratio scipy / core: {scipy_time / core_time:8.1f}")
        sim = GearSimulator(model, 1e-3, initial_inputs=StepInputs(speed=30.0), integrator="newmark")
        n = 20000
        start = time.perf_counter()
        for _ in range(n):
            sim.step(StepInputs(speed=30.0, roll_moment=10.0))
        newmark_us = (time.perf_counter() - start) / n * 1e6
        print(f"  step cost: core linear {core_time / (systems * steps) * 1e9:.0f} ns per system-step; C loop "
              f"{linear_c[0][1] / (systems * int(round(DURATION / linear_c[0][0]))) * 1e9:.0f} ns; GearSimulator "
              f"(Newmark, one run, the node's stepper) {newmark_us:.1f} us per step")

        # --- free play --------------------------------------------------------------------
        # Over 15 s many free-play runs are chaotic: a 1e-12 rad change of the initial yaw moves
        # their peak by several % (docs/physics.md), so no step converges the 15-s peaks. The
        # accuracy ladder therefore uses the first PREDICTABLE_WINDOW seconds of every run; the
        # timings are of the full 15-s sweep at the steps chosen there.
        free = GearModel(ps.gear, torsion=Torsion.FREE_PLAY)
        window = PREDICTABLE_WINDOW
        reference = free_play_peak_sweep(free, speeds, runways, window, step=STEP / 2).peak_lateral_acceleration
        nudged = free_play_peak_sweep(free, speeds, runways, window, step=STEP / 2,
                                      initial_yaw=1e-9).peak_lateral_acceleration
        predictable = np.abs(nudged / reference - 1) < ACCURACY / 10
        print(f"  free play: accuracy over the first {window:g} s (reference: the core at {STEP / 2:g} s) on the "
              f"{np.count_nonzero(predictable)} of {predictable.size} runs whose peak moves by < {ACCURACY / 10:.0e} when "
              f"the initial yaw moves by 1e-9 rad (the others are chaotic already); times over {DURATION:g} s")
        core_runs = []
        for h in FREE_PLAY_STEPS:
            short = free_play_peak_sweep(free, speeds, runways, window, step=h).peak_lateral_acceleration
            err = error(short, reference, predictable)
            if err <= ACCURACY or h == FREE_PLAY_STEPS[-1]:
                t0 = time.perf_counter()
                sweep = free_play_peak_sweep(free, speeds, runways, DURATION, step=h)
                core_runs.append((h, time.perf_counter() - t0, err))
                print(f"  free play, core at {h:g} s: {np.count_nonzero(sweep.diverged)} runs diverged")
                break
        target, reached = min(ACCURACY, core_runs[-1][2]), False
        c_runs = []
        for h in C_STEPS:
            _, peaks = c_sweep(lib, ps, tables, speeds, h, free_play=True, duration=window)
            err = error(peaks, reference, predictable)
            first_within = err <= ACCURACY and not reached
            reached |= err <= ACCURACY
            if first_within or err <= target or h in (C_STEPS[0], C_STEPS[-1]):
                elapsed, _ = c_sweep(lib, ps, tables, speeds, h, free_play=True)
                c_runs.append((h, elapsed, err))
            else:
                print(f"  free play, C loop at {h:g} s: peak error {err:.1e} over {window:g} s (not timed)")
            if err <= target:
                break
        compare("free play", core_runs, c_runs)
        print("  free play goal: the core within 3x of the C loop at equal accuracy (ratio C / core >= 0.33); the C loop "
              "here is a lower bound of the same update's cost (no crossing location), not the same exact update")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
