"""``nlg-analyze``: offline analysis front end of the physics core.

Every subcommand takes ``--config FILE`` (default: the shipped baseline.yaml) and ``--json``
for machine-readable output. Any error exits with status 2 and one line on stderr.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

# Only what every subcommand (and the parser) needs is imported here: `nlg-analyze sweep` is run as a
# fresh process, and matplotlib, scipy.signal/optimize and the continuation code cost about 2 s of CPU
# to import (python -X importtime; bench/README.md). Each command imports its own heavy modules.
from ..config_files import config_file
from ..core import parameters
from ..core.coupled_sweep import DEFAULT_COUPLED_STEP
from ..core.gear_model import N_STATES, THETA, GearModel, Torsion, WheelConfiguration
from ..core.runway import RUNWAY_CLASS_NAMES, TRACK_CORRELATIONS, RunwayProfile, SpeedRamp, psd_for_class
from ..core.runway_files import UNITS
from ..core.runway_source import is_class_name, runway_from_source
from ..core.sampled_track import EXTENSIONS
from ..core.simulation import Integrator
from ..core.sweeps import DEFAULT_RAMP_IN, DEFAULT_SETTLE
from ..core.vertical_path import VERTICAL_MODELS
from . import cli_types, ensemble_cli, runway_report

KMH = 1.0 / 3.6  # m/s per km/h


class UsageError(Exception):
    """A bad argument value: reported in one line."""


def _load(args: argparse.Namespace) -> parameters.ParameterSet:
    return parameters.load(args.config or config_file("baseline.yaml"))


def _model(args: argparse.Namespace, torsion: str = "linear") -> GearModel:
    return GearModel(_load(args).gear, wheels=args.wheels, torsion=torsion)


def cmd_params(args: argparse.Namespace) -> dict[str, Any]:
    ps = _load(args)
    return {"source": ps.source, "parameters": ps.gear.as_dict()}


def cmd_eigen(args: argparse.Namespace) -> dict[str, Any]:
    from ..core.stability import eigenvalues
    
    model = _model(args)
    spectra = [eigenvalues(model, v * KMH) for v in args.speeds_kmh]
    return {
        "speeds_kmh": args.speeds_kmh,
        "eigenvalues": [[[float(z.real), float(z.imag)] for z in spectrum] for spectrum in spectra],
    }


def cmd_critical_speed(args: argparse.Namespace) -> dict[str, Any]:
    from ..core.stability import critical_speeds
    
    torsion = Torsion.LINEAR if args.model == "linear" else Torsion.IN_GAP
    model = _model(args, torsion=torsion)
    crossings = critical_speeds(model, max_speed=args.max_kmh * KMH)
    onsets = [c for c in crossings if c.onset]
    return {
        "model": args.model,
        "critical_speeds_kmh": [c.speed_kmh for c in onsets],
        "frequencies_hz": [c.frequency for c in onsets],
        "restabilisation_speeds_kmh": [c.speed_kmh for c in crossings if not c.onset],
    }


def cmd_limit_cycle(args: argparse.Namespace) -> dict[str, Any]:
    from ..core.describing_function import limit_cycle
    
    model = _model(args, torsion=Torsion.FREE_PLAY)
    estimates = [limit_cycle(model, v * KMH) for v in args.speeds_kmh]
    return {
        "speeds_kmh": args.speeds_kmh,
        "theta_fp_rad": model.params.theta_fp,
        "yaw_amplitude_rad": [e.yaw_amplitude if e else None for e in estimates],
        "frequencies_hz": [e.frequency if e else None for e in estimates],
        "equivalent_stiffness_nm_per_rad": [e.equivalent_stiffness if e else None for e in estimates],
        "fundamental_lateral_acceleration_mps2": [e.fundamental_lateral_acceleration if e else None for e in estimates],
    }


def _runway(args: argparse.Namespace, ps: parameters.ParameterSet, source: str | None = None) -> RunwayProfile | None:
    """--runway CLASS|FILE (or `source`) as a RunwayProfile: core.runway_source, same as the runway node."""
    return runway_from_source(args.runway if source is None else source, ps.runway.omega_o, ps.runway.S_y,
                              args.seed, tracks=args.tracks, units=args.units, extension=args.extension)


def cmd_lco_branch(args: argparse.Namespace) -> dict[str, Any]:
    from ..core.free_play_regions import in_gap
    from ..core.lco_branch import lco_branches
    from ..core.stability import critical_speeds
    from . import plots
    from .lco_summary import branch_summary, describing_curve
    
    model = _model(args, torsion=Torsion.FREE_PLAY)
    gap = model.params.theta_fp
    low, high = args.speeds_kmh
    if args.start_amplitude is not None and not args.start_amplitude > gap:
        raise UsageError(f"--start-amplitude {args.start_amplitude:g} rad is inside the free-play gap "
                         f"(theta_fp = {gap:g} rad): a cycle must reach contact")
    starts = None if args.start_amplitude is None else (args.start_amplitude,)
    branches = lco_branches(model, low * KMH, high * KMH, start_amplitudes=starts, max_points=args.points)
    if not branches:
        boundaries = [c.speed_kmh for c in critical_speeds(in_gap(model), max_speed=high * KMH)]
        where = ", ".join(f"{b:.4g}" for b in boundaries) or "none"
        raise UsageError(f"--speeds-kmh {low:g}:{high:g}: no free-play limit cycle found in that range "
                         f"(stability boundaries of the in-gap system up to {high:g} km/h: {where})")
    result = branch_summary(model, branches, high)
    if args.png:
        speeds, described = describing_curve(model, low, high)
        plots.lco_branch(result, speeds, described, Path(args.png),
                         f"free-play limit cycles, no runway (θ_fp = {gap * 1e3:g} mrad)")
    return result


def cmd_stability_map(args: argparse.Namespace) -> dict[str, Any]:
    from ..core.fold_curve import fold_curves
    from ..core.hopf_curve import hopf_curves
    from ..core.parameter_axis import ParameterAxis
    from ..core.stability import eigenvalues
    from . import plots
    
    source = args.config or config_file("baseline.yaml")
    axis = ParameterAxis(parameters.read_document(source), args.y, str(source))
    low, high = args.y_range if args.y_range is not None else (0.5 * axis.nominal, 1.5 * axis.nominal)
    if not low < high:
        raise UsageError(f"--y-range needs LOW < HIGH (default: 0.5-1.5 x the nominal {args.y} = {axis.nominal:g}, "
                         "give --y-range for a nominal of 0)")
    for end in (low, high):  # both ends within the key's range (one line naming the key if not)
        axis.check(end)
    # the linear model's own Hopf curve, or for free play the in-gap system's: where its cycles start
    torsion = Torsion.LINEAR if args.model == "linear" else Torsion.IN_GAP
    speeds = (args.speeds_kmh[0] * KMH, args.speeds_kmh[1] * KMH)
    curves = hopf_curves(lambda v: GearModel(axis.gear(v), wheels=args.wheels, torsion=torsion), speeds, (low, high),
                         max_points=args.points)
    result: dict[str, Any] = {
        "x": "speed", "y": args.y, "y_unit": axis.unit, "y_nominal": axis.nominal, "y_range": [low, high],
        "model": args.model,
        "curve": "linear Hopf (critical shimmy speed)" if args.model == "linear" else
                 "cycle onset: Hopf curve of the in-gap system (cycles are born at theta_fp there)",
        # flat arrays in continuation order, `curve_index` telling the curves apart
        "speeds_kmh": [p.speed / KMH for c in curves for p in c.points],
        "values": [p.value for c in curves for p in c.points],
        "frequencies_hz": [p.frequency for c in curves for p in c.points],
        "curve_index": [i for i, c in enumerate(curves) for _ in c.points],
        "ends": [f"curve {i}: {end}" for i, c in enumerate(curves) for end in c.ends],
    }
    if args.model == "free-play" and not args.skip_folds:  # the saddle-nodes of the cycles, continued from the folds of a few branches
        folds = fold_curves(lambda v: GearModel(axis.gear(v), wheels=args.wheels, torsion=Torsion.FREE_PLAY),
                            (speeds[0], speeds[1]), (low, high), max_points=args.points)
        gap_of = {id(c): axis.gear(c.points[0].value).theta_fp for c in folds if c.points}
        result.update({
            "fold_speeds_kmh": [p.speed / KMH for c in folds for p in c.points],
            "fold_values": [p.value for c in folds for p in c.points],
            "fold_amplitude_over_fp": [p.theta_amplitude / gap_of[id(c)] for c in folds for p in c.points],
            "fold_curve_index": [i for i, c in enumerate(folds) for _ in c.points],
            # g = 0 at a +1 multiplier: a saddle-node of cycles, or a symmetry-breaking branch point
            "fold_kind": [p.fold_kind for c in folds for p in c.points],
            "fold_ends": [f"fold curve {i}: {end}" for i, c in enumerate(folds) for end in c.ends],
        })
    if not result["speeds_kmh"] and not result.get("fold_speeds_kmh"):
        # nothing to map: say which side of the boundary the whole window is on (one line, as lco-branch)
        middle = GearModel(axis.gear((low + high) / 2), wheels=args.wheels, torsion=torsion)
        v_mid = (speeds[0] + speeds[1]) / 2
        state = "unstable" if eigenvalues(middle, v_mid)[0].real > 0 else "stable"
        raise UsageError(f"--y {args.y}: no stability boundary in {args.speeds_kmh[0]:g}:{args.speeds_kmh[1]:g} km/h "
                         f"for {args.y} in [{low:g}, {high:g}] {axis.unit}; the "
                         f"{'linear' if args.model == 'linear' else 'in-gap'} system is {state} there "
                         f"(at {v_mid / KMH:g} km/h, {args.y} = {(low + high) / 2:g})")
    if args.png:
        plots.stability_map(result, Path(args.png))
    return result


def _ramp(args: argparse.Namespace) -> SpeedRamp:
    """--ramp or --speed-kmh in SI units; SpeedRamp says whether it is a ramp (UsageError why not)."""
    try:
        if args.ramp is None:
            return SpeedRamp.constant(args.speed_kmh * KMH)
        start, end, rate, *hold = args.ramp
        return SpeedRamp(start_speed=start * KMH, end_speed=end * KMH, rate=rate, hold_before=hold[0] if hold else 0.0)
    except ValueError as exc:
        given = f"--speed-kmh {args.speed_kmh:g}" if args.ramp is None else f"--ramp {','.join(map(str, args.ramp))}"
        raise UsageError(f"{given}: {exc}") from None


def cmd_simulate(args: argparse.Namespace) -> dict[str, Any]:
    from ..core.scenario import Scenario
    from ..core.scenario import run as run_scenario
    from ..core.static_start import static_state
    from . import plots
    
    ps = _load(args)
    model = GearModel(ps.gear, wheels=args.wheels, torsion=args.model)
    if args.out and Path(args.out).suffix not in (".csv", ".npz"):
        raise UsageError(f"--out must end in .csv or .npz, got {Path(args.out).name}")
    vertical = replace(ps.vertical, vertical_model=args.vertical_model) if args.vertical_model else ps.vertical
    if vertical.vertical_model == "tyre-spring" and not vertical.sprung_mass > 0:
        raise UsageError(f"--vertical-model tyre-spring: vertical.unsprung_mass {vertical.unsprung_mass:g} kg must be "
                         f"below gear.N / g = {ps.gear.N / 9.80665:g} kg")
    scenario = Scenario(model, _ramp(args), duration=args.duration, dt=args.dt, runway=_runway(args, ps),
                        nose_load=ps.runway.N_ng, vertical_coupling=not args.no_vertical_coupling,
                        integrator=Integrator(args.integrator), vertical=vertical)
    if not args.settle_s < args.duration:
        raise UsageError(f"--settle-s {args.settle_s:g} s must be shorter than --duration {args.duration:g} s "
                         "(the peak is taken after the settling window; --settle-s 0: over the whole run)")
    start = "rest"
    z0 = np.zeros(N_STATES)
    if not args.from_rest:  # the static state of the inputs at t0 (core/static_start.py): no start-up jolt
        first = {k: float(v[0]) for k, v in scenario.inputs().items()}
        load = ps.gear.N - first["vertical_force"] if scenario.vertical_coupling else ps.gear.N
        static = static_state(model, first["speed"], load, first["roll_moment"])
        if static is not None:
            z0, start = static, "static"
        else:
            start = "rest (no unique static state: speed 0 at t0)"
    z0[THETA] += args.initial_yaw_angle
    scenario = replace(scenario, initial_state=z0)
    result = run_scenario(scenario)
    series = result.series
    if args.out:
        out = Path(args.out)
        if out.suffix == ".npz":
            np.savez_compressed(out, **series)
        elif out.suffix == ".csv":
            names = list(series)
            table = np.column_stack([series[n].astype(float) for n in names])
            np.savetxt(out, table, delimiter=",", header=",".join(names), comments="", fmt="%.10g")
        else:
            raise UsageError(f"--out must end in .csv or .npz, got {out.name}")
    if args.png:
        plots.time_histories(series, Path(args.png), f"{args.model}, {args.runway}, seed {args.seed}")
    settled = series["time"] >= series["time"][0] + args.settle_s - 0.5 * args.dt
    return {
        "model": args.model,
        "runway": args.runway,
        "seed": args.seed,
        "dt_s": args.dt,
        "integrator": args.integrator,
        "start": start,
        "initial_yaw_angle_rad": args.initial_yaw_angle,
        "settle_s": args.settle_s,
        "steps": int(series["time"].size - 1),
        "completed": result.completed,
        "diverged": result.diverged,
        # after the settling window (none left if the run diverged before it: nan)
        "peak_lateral_acceleration_mps2": _peak(series["lateral_acceleration"], settled),
        "peak_hub_lateral_acceleration_mps2": _peak(series["hub_lateral_acceleration"], settled),
        "peak_whole_run_lateral_acceleration_mps2": result.peak_lateral_acceleration(),
        "wheel_unloaded_steps": result.unloaded_steps,
        "first_wheel_unloaded_s": result.first_unloaded_time,
        "vertical_model": vertical.vertical_model,
        # tyre-spring: samples with a tyre off the ground and the first of them (0 / null with rigid-eq4)
        "lift_off_steps": result.lift_off_steps,
        "first_lift_off_s": result.first_lift_off_time,
    }


def _peak(values: np.ndarray, counted: np.ndarray) -> float:
    return float(np.max(np.abs(values[counted]))) if counted.any() else float("nan")


def cmd_profile(args: argparse.Namespace) -> dict[str, Any]:
    from scipy.signal import welch
    
    from . import plots
    
    ps = _load(args)
    if args.runway == "none" or not is_class_name(args.runway):
        raise UsageError("profile needs a runway class other than 'none' (a file: nlg-analyze runway FILE)")
    runway = _runway(args, ps)
    assert runway is not None
    psd = psd_for_class(args.runway, ps.runway.omega_o)
    spacing = 0.25 / psd.cutoff  # 8 samples per shortest wavelength
    x = np.arange(int(args.length / spacing)) * spacing
    left, right = runway.left.elevation(x), runway.right.elevation(x)
    freq, measured = welch(left, fs=1.0 / spacing, nperseg=min(x.size, 2**14))
    if args.png:
        view = x < min(args.length, 200.0)
        plots.profile_and_psd(x[view], left[view], right[view], freq, measured, psd.density(freq), Path(args.png),
                              _class_label(args.runway, psd))
    return {
        "runway": args.runway,
        "seed": args.seed,
        "length_m": float(x[-1]),
        "variance_eq1_m2": psd.variance(),
        "variance_measured_m2": float(np.var(left)),
        "rms_m": float(np.std(left)),
    }


def _class_label(name: str, psd: object) -> str:
    """A plot title: the class and its constants (Eq. 1's eta_rc and nu, or a power law's G_d(n0))."""
    if hasattr(psd, "roughness"):
        return f"{name}: η_rc = {psd.roughness:g} m, ν = {psd.correlation:g} cycle/m"
    return f"{name}: G_d(n₀) = {psd.reference_density:g} m³, n₀ = 0.1 cycle/m, w = 2"


def cmd_sweep(args: argparse.Namespace) -> dict[str, Any]:
    from ..core.coupled_sweep import coupled_peak_sweep, divergence_speeds
    from ..core.sweeps import free_play_peak_sweep, linear_peak_sweep
    
    ps = _load(args)
    model = GearModel(ps.gear, wheels=args.wheels, torsion=args.model)
    runways: dict[str, RunwayProfile | None] = {}
    for name in args.runways:
        if name == "none" and args.model == "linear":
            raise UsageError("--runways 'none' only with --model free-play")
        runways[name] = _runway(args, ps, name)
    if args.speeds_kmh is not None:
        speeds_kmh = np.asarray(args.speeds_kmh)
    else:
        low, high, count = args.speeds_kmh_range or [0.0, 300.0, 61.0]
        speeds_kmh = np.linspace(low, high, int(count))
    settling = ensemble_cli.settling_of(args)
    if not settling.settle < args.duration:
        raise UsageError(f"--settle {settling.settle:g} s must be below --duration {args.duration:g} s")
    bar = _ProgressBar("sweep") if not args.json else None
    vertical = replace(ps.vertical, vertical_model=args.vertical_model) if args.vertical_model else ps.vertical
    if args.vertical_model and not args.vertical_coupling:
        raise UsageError("--vertical-model needs --vertical-coupling (without it N' = N: no vertical path enters)")
    if args.vertical_coupling:
        if args.initial_yaw or "none" in runways:
            raise UsageError("--vertical-coupling: runways only (no 'none', no --initial-yaw: N' follows a runway)")
        if vertical.vertical_model == "tyre-spring" and not vertical.sprung_mass > 0:
            raise UsageError(f"--vertical-model tyre-spring: vertical.unsprung_mass {vertical.unsprung_mass:g} kg must "
                             f"be below gear.N / g = {ps.gear.N / 9.80665:g} kg")
        sweep = coupled_peak_sweep(model, speeds_kmh * KMH, runways, args.duration, vertical,  # type: ignore[arg-type]
                                   step=args.step or DEFAULT_COUPLED_STEP, nose_load=ps.runway.N_ng,
                                   settling=settling, progress=bar)
    elif args.model == "linear":
        sweep = linear_peak_sweep(model, speeds_kmh * KMH, runways, args.duration, step=args.step or 5e-4,  # type: ignore[arg-type]
                                  nose_load=ps.runway.N_ng, progress=bar, settling=settling)
    else:
        sweep = free_play_peak_sweep(model, speeds_kmh * KMH, runways, args.duration, step=args.step or 5e-4,
                                     initial_yaw=args.initial_yaw, progress=bar, settling=settling)
    if bar is not None:
        bar.close()
    if args.png:
        from . import plots

        coupling = f"N' = N - F_zex ({vertical.vertical_model})" if args.vertical_coupling else "N' = N"
        plots.peak_sweep(speeds_kmh, sweep.runways, sweep.peak_lateral_acceleration, sweep.unloaded_fraction,
                         Path(args.png), f"{args.model} model, {coupling}, {args.duration:g} s per run, seed {args.seed}")
    return {
        "model": args.model,
        "speeds_kmh": speeds_kmh.tolist(),
        "runways": list(sweep.runways),
        "peak_lateral_acceleration_mps2": sweep.peak_lateral_acceleration.tolist(),
        "wheel_unloaded_fraction": [[None if np.isnan(v) else v for v in row] for row in sweep.unloaded_fraction.tolist()],
        "duration_s": sweep.duration,
        "step_s": sweep.step,
        "settle_s": sweep.settling.settle,  # peaks count from t = settle_s on
        "ramp_in_s": sweep.settling.ramp_in,  # runway faded in over [0, ramp_in_s] (0: from rest, a step)
        # N' = N - F_zex in the stiffness (vertical_model's path), or N' = N; with the coupling a run that left the
        # model's domain is diverged (peak null) and divergence_speed_kmh is the lowest such speed per runway
        "vertical_coupling": bool(args.vertical_coupling),
        "vertical_model": vertical.vertical_model if args.vertical_coupling else None,
        "diverged": sweep.diverged.tolist() if sweep.diverged is not None else None,
        "divergence_speed_kmh": ({k: None if v is None else v / KMH for k, v in divergence_speeds(sweep).items()}
                                 if args.vertical_coupling else None),
    }


class _ProgressBar:
    """A one-line progress bar on stderr (the core reports fractions, the CLI draws them)."""

    def __init__(self, label: str) -> None:
        self.label = label
        self.shown = -1

    def __call__(self, fraction: float) -> None:
        percent = int(fraction * 100)
        if percent != self.shown:
            self.shown = percent
            filled = percent // 4
            sys.stderr.write(f"\r{self.label} [{'#' * filled}{'.' * (25 - filled)}] {percent:3d}%")
            sys.stderr.flush()

    def close(self) -> None:
        sys.stderr.write("\n")


def cmd_reproduce(args: argparse.Namespace) -> dict[str, Any]:
    from .reproduce import reproduce

    baseline = Path(args.config) if args.config else config_file("baseline.yaml")
    out = Path(args.out)
    if not out.parent.is_dir():
        raise UsageError(f"--out directory {out.parent} does not exist")
    claims = reproduce(parameters.load(baseline), baseline, out, quick=args.quick)
    return {"report": str(out), "claims": [f"{c.claim}: {c.verdict}" for c in claims]}


def _print_text(result: dict[str, Any]) -> None:
    for key, value in result.items():
        if isinstance(value, dict):
            print(f"{key}:")
            for k, v in value.items():
                print(f"  {k:10s} {v:.6g}" if isinstance(v, float) else f"  {k:10s} {v}")
        elif key == "peak_lateral_acceleration_mps2" and "runways" in result:  # a sweep's table
            print("V [km/h]  " + "  ".join(f"{name:>28s}" for name in result["runways"]))
            for i, speed in enumerate(result["speeds_kmh"]):
                cells = [f"{value[r][i]:12.5g} m/s2" + ("" if result["wheel_unloaded_fraction"][r][i] is None else
                         f" ({result['wheel_unloaded_fraction'][r][i]:4.0%} unl.)") for r in range(len(value))]
                print(f"{speed:8.1f}  " + "  ".join(f"{c:>28s}" for c in cells))
        elif key in ("speeds_kmh", "wheel_unloaded_fraction") and "peak_lateral_acceleration_mps2" in result:
            continue
        elif key == "eigenvalues":
            for speed, spectrum in zip(result["speeds_kmh"], value):
                text = ", ".join(f"{re:.4g}{im:+.4g}j" for re, im in spectrum)
                print(f"V = {speed:g} km/h: {text}")
        elif isinstance(value, list) and not value:
            print(f"{key}: (none)")
        elif isinstance(value, list) and all(isinstance(v, bool) for v in value):
            print(f"{key}: {', '.join('yes' if v else 'no' for v in value)}")
        elif isinstance(value, list) and all(isinstance(v, str) for v in value):
            print(f"{key}: {', '.join(value)}")
        elif isinstance(value, list):
            print(f"{key}: {', '.join('-' if v is None else f'{v:.6g}' for v in value) if value else '(none)'}")
        else:
            print(f"{key}: {value}")


class _OneLineParser(argparse.ArgumentParser):
    """Usage errors in one line (no usage dump): `nlg-analyze <cmd>: error: ...`."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _OneLineParser(
        prog="nlg-analyze", description="Offline analysis of the 5-DOF nose-landing-gear shimmy model."
    )
    sub = parser.add_subparsers(dest="command", required=True)

    def add(name: str, func: Callable[[argparse.Namespace], dict[str, Any]], text: str) -> argparse.ArgumentParser:
        p = sub.add_parser(name, help=text, description=text)
        p.add_argument("--config", help="parameter file (default: shipped config/baseline.yaml)")
        p.add_argument("--json", action="store_true", help="print machine-readable JSON")
        p.add_argument("--wheels", choices=[w.value for w in WheelConfiguration], default="dual")
        p.set_defaults(func=func)
        return p

    add("params", cmd_params, "the resolved parameter set in SI units, keyed by the paper's symbols")
    p = add("eigen", cmd_eigen, "eigenvalues of the linear first-order system at given speeds")
    p.add_argument("--speeds-kmh", type=cli_types.speeds, required=True, help="e.g. 50,100,200 or 0:300:31")
    p = add("critical-speed", cmd_critical_speed, "critical shimmy speeds (onsets of instability)")
    p.add_argument("--model", choices=["linear", "in-gap"], default="linear")
    p.add_argument("--max-kmh", type=cli_types.positive, default=600.0)
    p = add("limit-cycle", cmd_limit_cycle,
            "describing-function estimate of the free-play limit cycle (yaw amplitude, frequency) at given speeds")
    p.add_argument("--speeds-kmh", type=cli_types.speeds, required=True, help="e.g. 15,54,150 or 10:150:15")
    p = add("lco-branch", cmd_lco_branch,
            "free-play limit cycles against speed: exact shooting, pseudo-arclength continuation, Floquet stability")
    p.add_argument("--speeds-kmh", type=cli_types.speed_span, default=[10.0, 300.0], help="LOW:HIGH km/h")
    p.add_argument("--start-amplitude", type=cli_types.positive, default=None,
                   help="rad, yaw amplitude of the first-harmonic start guesses (> theta_fp; default a ladder "
                        "1.01-2 theta_fp)")
    p.add_argument("--points", type=cli_types.whole, default=100, help="most points a branch has")
    p.add_argument("--png", help="bifurcation diagram with the describing-function curve")
    p = add("stability-map", cmd_stability_map,
            "two-parameter stability map: the Hopf curve in (speed, PARAM), continued by pseudo-arclength; for "
            "free play the cycles' onset (in-gap Hopf) and fold curves")
    p.add_argument("--x", choices=["speed"], default="speed", help="the first axis (speed)")
    p.add_argument("--y", required=True, help="a gear key of the config (C_Sh, Omega, gamma, L_cg, theta_fp, N, ...)")
    p.add_argument("--y-range", type=cli_types.value_span, default=None,
                   help="LOW:HIGH in the key's unit (default 0.5-1.5 x nominal)")
    p.add_argument("--speeds-kmh", type=cli_types.speed_window, default=[0.0, 600.0], help="LOW:HIGH km/h")
    p.add_argument("--model", choices=["linear", "free-play"], default="linear")
    p.add_argument("--points", type=cli_types.whole, default=200, help="most points a curve has")
    p.add_argument("--skip-folds", action="store_true",
                   help="free play: only the onset curve (the fold curves cost three lco-branch runs to seed)")
    p.add_argument("--png", help="the map")
    p = add("simulate", cmd_simulate, "one time-domain run (exact stepping, or Newmark-beta) at a speed or along a ramp")
    speed = p.add_mutually_exclusive_group(required=True)
    speed.add_argument("--speed-kmh", type=cli_types.finite, help="constant speed")
    speed.add_argument("--ramp", type=cli_types.ramp_spec, help="START_KMH,END_KMH,RATE_MPS2[,HOLD_S]")
    p.add_argument("--model", choices=[t.value for t in Torsion], default="linear")
    _runway_args(p)
    p.add_argument("--duration", type=cli_types.positive, default=15.0, help="s")
    p.add_argument("--dt", type=cli_types.positive, default=1e-4, help="fixed step, s")
    p.add_argument("--integrator", choices=[i.value for i in Integrator], default=Integrator.EXACT.value,
                   help="exact: the exact response to the inputs held over each step (the gear_dynamics node's "
                        "default); newmark: the paper's Newmark-beta")
    p.add_argument("--initial-yaw-angle", type=cli_types.finite, default=0.0,
                   help="rad, added to theta of the start state (a disturbance, as the node's initial_yaw_angle)")
    p.add_argument("--from-rest", action="store_true",
                   help="start from rest (the old behaviour: the runway's roll moment is a step at t = 0); default: "
                        "the gear's static state under the inputs at t = 0")
    p.add_argument("--settle-s", type=cli_types.non_negative, default=1.0,
                   help="s at the start excluded from the reported peaks (the start transient; 0: whole run)")
    p.add_argument("--no-vertical-coupling", action="store_true",
                   help="keep N' = N in the stiffness (F_zex still reported, Eq. 4 validity still flagged)")
    p.add_argument("--vertical-model", choices=VERTICAL_MODELS, default=None,
                   help="vertical path of F_zex (default: the config's vertical.vertical_model): rigid-eq4 (Eq. 4) or "
                        "tyre-spring (unsprung mass on the tyres under the oleo, lift-off, N' >= 0; docs/runway.md)")
    p.add_argument("--out", help="time histories to FILE.csv or FILE.npz")
    p.add_argument("--png", help="plot of y, theta, Delta, lateral acceleration, speed")
    p = add("sweep", cmd_sweep, "peak lateral acceleration vs speed for runway classes or files (Figs 13/16)")
    p.add_argument("--runways", type=lambda t: [x for x in t.split(",") if x], default=["smooth-correlated"],
                   help="comma-separated runway classes or CSV/ERD profile files")
    _runway_source_args(p)
    sweep_speeds = p.add_mutually_exclusive_group()
    sweep_speeds.add_argument("--speeds-kmh", type=cli_types.speeds, default=None, help="comma list or A:B:N km/h")
    sweep_speeds.add_argument("--speeds-kmh-range", type=cli_types.range_spec, default=None,
                              help="LOW,HIGH,COUNT (default 0,300,61; the same as --speeds-kmh 0:300:61)")
    p.add_argument("--duration", type=cli_types.positive, default=15.0, help="s per run")
    p.add_argument("--step", type=cli_types.positive, default=None,
                   help="s (exact stepping: sets the resolution only; default 5e-4)")
    p.add_argument("--model", choices=["linear", "free-play"], default="linear")
    p.add_argument("--initial-yaw", type=cli_types.finite, default=0.0, help="rad, free-play runs (Fig. 17: e.g. 1e-3)")
    p.add_argument("--settle", type=cli_types.non_negative, default=None,
                   help=f"s: peaks count from this time on (default {DEFAULT_SETTLE:g} s, half a run shorter than "
                        f"{2 * DEFAULT_SETTLE:g} s, 0 with --from-rest; "
                        "Fig. 17 steady state: e.g. half the duration)")
    p.add_argument("--from-rest", action="store_true",
                   help=f"the old start: at rest with the runway switched on at t = 0 (no {DEFAULT_RAMP_IN:g} s "
                        "fade-in) and, unless --settle, the whole-run peak")
    p.add_argument("--vertical-coupling", action="store_true",
                   help="N' = N - F_zex in the stiffness at every step (a time-varying system: exact steps with N' held "
                        f"per step, default --step {DEFAULT_COUPLED_STEP:g} s; slower); default N' = N")
    p.add_argument("--vertical-model", choices=VERTICAL_MODELS, default=None,
                   help="with --vertical-coupling: the vertical path (default: the config's vertical.vertical_model)")
    p.add_argument("--png", help="plot of the peaks against speed")
    p = add("ensemble", lambda args: ensemble_cli.cmd_ensemble(args, _load(args)),
            "peak lateral acceleration over N runway realisations per class: mean, s.e., p5/p50/p95, P(> limit); "
            "serial, process pool or Dask (docs/ensembles.md)")
    ensemble_cli.add_arguments(p)
    p = add("reproduce", cmd_reproduce, "regenerate docs/reproduction.md: each claim of the paper vs this model")
    p.add_argument("--out", default=str(Path(__file__).resolve().parents[3] / "docs" / "reproduction.md"))
    p.add_argument("--quick", action="store_true", help="shorter simulations (for tests)")
    p = add("profile", cmd_profile, "a runway realisation and its periodogram against Eq. 1")
    _runway_args(p, default="smooth-correlated")
    p.add_argument("--length", type=cli_types.positive, default=5000.0, help="m of track")
    p.add_argument("--png", help="plot of the tracks and the PSD")
    p = add("runway", lambda args: runway_report.cmd_runway(args, _load(args)),
            "PSD (Welch) against the class, ISO 8608 class and Boeing Bump Index of a runway class or profile file")
    runway_report.add_arguments(p)
    return parser


def _runway_args(p: argparse.ArgumentParser, default: str = "none") -> None:
    p.add_argument("--runway", type=_runway_source, default=default, metavar="CLASS|FILE",
                   help=f"runway class ({', '.join(RUNWAY_CLASS_NAMES)}) or a CSV/ERD profile file")
    _runway_source_args(p)


def _runway_source_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--seed", type=cli_types.seed, default=1, help="seed of a class realisation")
    p.add_argument("--tracks", choices=TRACK_CORRELATIONS, default="independent",
                   help="second track of a class: independent (the paper) or from an isotropic surface")
    p.add_argument("--units", choices=sorted(set(UNITS) & {"m", "ft"}), default=None,
                   help="units of a CSV profile whose columns carry none")
    p.add_argument("--extension", choices=EXTENSIONS, default="none",
                   help="past the end of a profile file: none (a longer run is an error), loop, mirror")


def _runway_source(text: str) -> str:
    """A class name, or a path that exists (the file itself is read, and checked, by the command)."""
    if is_class_name(text) or Path(text).is_file():
        return text
    raise argparse.ArgumentTypeError(f"invalid choice: {text!r} is neither a runway class "
                                     f"({', '.join(RUNWAY_CLASS_NAMES)}) nor an existing profile file")




def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse already printed usage + one error line
        return int(exc.code or 0)
    try:
        result = args.func(args)
    except (parameters.ParameterError, UsageError, ensemble_cli.EnsembleError, ValueError, OSError) as exc:
        print(f"nlg-analyze {args.command}: error: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(result, indent=None if args.command == "eigen" else 2, default=_json_default))
    elif args.command == "ensemble":
        ensemble_cli.print_text(result)
    else:
        _print_text(result)
    return 0


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


if __name__ == "__main__":
    sys.exit(main())
