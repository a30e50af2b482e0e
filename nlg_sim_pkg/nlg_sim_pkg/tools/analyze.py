"""``nlg-analyze``: offline analysis front end of the physics core.

Every subcommand takes ``--config FILE`` (default: the shipped baseline.yaml) and ``--json``
for machine-readable output. Any error exits with status 2 and one line on stderr.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any, Callable, Sequence

import numpy as np

from ..config_files import config_file
from ..core import parameters
from ..core.gear_model import GearModel, Torsion, WheelConfiguration
from ..core.stability import critical_speeds, eigenvalues

KMH = 1.0 / 3.6  # m/s per km/h


class UsageError(Exception):
    """A bad argument value: reported in one line."""


def _speed_list(text: str) -> list[float]:
    try:
        values = [float(part) for part in text.split(",") if part.strip() != ""]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated speeds in km/h, got {text!r}") from None
    if not values or any(not math.isfinite(v) or v < 0 for v in values):
        raise argparse.ArgumentTypeError(f"speeds must be finite and >= 0 km/h, got {text!r}")
    return values


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text!r}")
    return value


def _load(args: argparse.Namespace) -> parameters.ParameterSet:
    return parameters.load(args.config or config_file("baseline.yaml"))


def _model(args: argparse.Namespace, torsion: str = "linear") -> GearModel:
    return GearModel(_load(args).gear, wheels=args.wheels, torsion=torsion)


def cmd_params(args: argparse.Namespace) -> dict[str, Any]:
    ps = _load(args)
    return {"source": ps.source, "parameters": ps.gear.as_dict()}


def cmd_eigen(args: argparse.Namespace) -> dict[str, Any]:
    model = _model(args)
    spectra = [eigenvalues(model, v * KMH) for v in args.speeds_kmh]
    return {
        "speeds_kmh": args.speeds_kmh,
        "eigenvalues": [[[float(z.real), float(z.imag)] for z in spectrum] for spectrum in spectra],
    }


def cmd_critical_speed(args: argparse.Namespace) -> dict[str, Any]:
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


def _print_text(result: dict[str, Any]) -> None:
    for key, value in result.items():
        if isinstance(value, dict):
            print(f"{key}:")
            for k, v in value.items():
                print(f"  {k:10s} {v:.6g}" if isinstance(v, float) else f"  {k:10s} {v}")
        elif key == "eigenvalues":
            for speed, spectrum in zip(result["speeds_kmh"], value):
                text = ", ".join(f"{re:.4g}{im:+.4g}j" for re, im in spectrum)
                print(f"V = {speed:g} km/h: {text}")
        elif isinstance(value, list):
            print(f"{key}: {', '.join(f'{v:.6g}' for v in value) if value else '(none)'}")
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
    p.add_argument("--speeds-kmh", type=_speed_list, required=True, help="e.g. 50,100,200")
    p = add("critical-speed", cmd_critical_speed, "critical shimmy speeds (onsets of instability)")
    p.add_argument("--model", choices=["linear", "in-gap"], default="linear")
    p.add_argument("--max-kmh", type=_positive, default=600.0)
    return parser




def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse already printed usage + one error line
        return int(exc.code or 0)
    try:
        result = args.func(args)
    except (parameters.ParameterError, UsageError, ValueError, FileNotFoundError) as exc:
        print(f"nlg-analyze {args.command}: error: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(result, indent=None if args.command == "eigen" else 2, default=_json_default))
    else:
        _print_text(result)
    return 0


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


if __name__ == "__main__":
    sys.exit(main())
