"""Gear and runway parameters: loading, validation and resolution to SI coefficients.

The input file (``config/baseline.yaml``) holds Table 1 of the paper as printed (damping as
fractions of critical, torsional stiffness through Omega = omega_theta/omega_S, the c.g. yaw
inertia I_cg) plus documented assumptions (docs/parameters.md). :func:`resolve` turns it into
the coefficients the equations of motion use (Eqs 7-25), keyed by the paper's symbols.

Every key is required and every unknown key is refused, so that a typo never silently falls
back to a default. A refused value raises :class:`ParameterError` with one line naming the key,
its unit and the allowed range.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Any

import yaml

from .vertical_path import VERTICAL_MODELS, VerticalParameters


class ParameterError(ValueError):
    """A parameter set was refused: the message names the key, its unit and its range."""


@dataclass(frozen=True)
class Spec:
    """One parameter: name, default, meaning, unit and allowed values (a range or choices).

    The type of ``default`` is the parameter's type (for a node parameter its ROS type: an int is
    not a float, a bool is neither). ``default`` None: a number, int or float, with no default
    (every key of the parameter file is required). The node side (descriptors, declaration)
    is :mod:`nlg_sim_pkg.nodes.ros_params`; this class needs no ROS.
    """

    name: str
    default: Any
    description: str
    unit: str = "-"
    low: float | None = None  # bounds of a number, inclusive (low: exclusive with low_open)
    high: float | None = None
    choices: tuple[str, ...] | None = None  # allowed values of a string
    read_only: bool = True  # node parameter: only read at start (restart the node to change it)
    low_open: bool = False  # True: value must be > low (not >=)

    def range_text(self) -> str:
        if self.choices is not None:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        if self.low is not None and self.high is not None:
            left = "(" if self.low_open else "["
            return f"{left}{self.low:g}, {self.high:g}] {self.unit}"
        return "any " + ("number" if self.default is None else type(self.default).__name__)

    def describe(self) -> str:
        text = f"{self.description} [{self.unit}], {self.range_text()}"
        return text + ("" if self.read_only else "; can be changed while running")

    def refusal(self, value: Any, where: str | None = None) -> str | None:
        """None when value is acceptable, else the reason in one line naming where (default: the
        name), the unit and the range."""
        where = where or self.name
        expected = type(self.default)
        if self.default is None:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                return f"{where} must be a number in {self.unit} ({self.range_text()}), got {value!r}"
        elif expected is float and isinstance(value, int) and not isinstance(value, bool):
            return f"{where} must be a floating-point number in {self.unit} (write {value}.0), got {value!r}"
        elif not isinstance(value, expected) or (expected is int and isinstance(value, bool)):
            return f"{where} must be of type {expected.__name__}, got {value!r}"
        if self.choices is not None and value not in self.choices:
            return f"{where} = {value!r} is not {self.range_text()} ({self.description})"
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return None  # a string or a bool: its type and choices are all there is
        finite = not isinstance(value, float) or math.isfinite(value)
        if self.low is None and self.high is None:
            return None if finite else f"{where} [{self.unit}] must be finite, got {value!r}"
        too_low = self.low is not None and (value <= self.low if self.low_open else value < self.low)
        too_high = self.high is not None and value > self.high
        if not finite or too_low or too_high:
            return f"{where} = {value!r} {self.unit} is outside {self.range_text()} ({self.description})"
        return None

    def check(self, value: Any, where: str | None = None) -> Any:
        """value if acceptable (a number without default: as float), else ParameterError why not."""
        reason = self.refusal(value, where)
        if reason is not None:
            raise ParameterError(reason)
        return float(value) if self.default is None else value


def _key(name: str, unit: str, low: float, high: float, description: str, low_open: bool = False) -> Spec:
    """A key of the parameter file: a number in [low, high] (or (low, high]), required."""
    return Spec(name, None, description, unit, low, high, low_open=low_open)


def _table(*specs: Spec) -> dict[str, Spec]:
    return {spec.name: spec for spec in specs}


# Input keys of the `gear:` section (Table 1 + assumptions). Ranges are physical plausibility
# bounds for a nose gear, wide enough for parameter studies, narrow enough to catch unit slips.
GEAR_SPECS: dict[str, Spec] = _table(
    _key("m", "kg", 0.0, 1e4, "mass of the wheel-strut assembly", low_open=True),
    _key("I_cg", "kg m^2", 0.0, 1e3, "yaw inertia about the assembly c.g.", low_open=True),
    _key("I_P", "kg m^2", 0.0, 1e2, "polar inertia of the wheels (gyroscopic term)"),
    _key("I_alpha", "kg m^2", 0.0, 1e3, "roll inertia of the wheel assembly", low_open=True),
    _key("L", "m", -1.0, 1.0, "mechanical trail"),
    _key("L_cg", "m", -1.0, 1.0, "c.g. offset from the gear vertical axis"),
    _key("R", "m", 0.0, 2.0, "rolling radius", low_open=True),
    _key("L_aw", "m", 0.0, 2.0, "wheel plane to gear axis (dual wheel)"),
    _key("gamma", "rad", -0.8, 0.8, "gear attitude angle"),
    _key("theta_fp", "rad", 0.0, 0.1, "torsional free play (half gap)"),
    _key("N", "N", 0.0, 1e7, "static gear vertical reaction", low_open=True),
    _key("K_S", "N/m", 0.0, 1e10, "strut lateral stiffness", low_open=True),
    _key("Omega", "-", 0.0, 100.0, "omega_theta / omega_S", low_open=True),
    _key("K_alpha", "N m/rad", 0.0, 1e10, "roll stiffness", low_open=True),
    _key("zeta_S", "-", 0.0, 1.0, "lateral damping ratio"),
    _key("zeta_theta", "-", 0.0, 1.0, "torsional damping ratio"),
    _key("zeta_alpha", "-", 0.0, 1.0, "roll damping ratio"),
    _key("C_Sh", "N m s/rad", 0.0, 1e7, "shimmy damper coefficient"),
    _key("K_Delta", "N/m", 0.0, 1e10, "tyre lateral stiffness", low_open=True),
    _key("C_Delta", "N s/m", 0.0, 1e7, "tyre lateral damping"),
    _key("K_psi", "N m/rad", 0.0, 1e8, "tyre torsional stiffness"),
    _key("C_psi", "N m s/rad", 0.0, 1e6, "tyre torsional damping"),
    _key("C1", "s", 0.0, 1.0, "tyre yaw time constant", low_open=True),
    _key("C", "rad/N", 0.0, 1.0, "tyre yaw coefficient"),
    _key("K_Zt", "N/m", 0.0, 1e10, "tyre vertical stiffness"),
    _key("mu_r", "-", 0.0, 1.0, "rolling friction coefficient"),
)

RUNWAY_SPECS: dict[str, Spec] = _table(
    _key("S_y", "m", 0.0, 5.0, "distance between the two tyre contact points", low_open=True),
    _key("omega_o", "cycle/m", 0.0, 1e3, "PSD spatial cut-off (Eq. 1)", low_open=True),
    _key("N_ng", "N", 0.0, 1e7, "nose load of Eq. 4"),
    _key("eta_rc", "m", 0.0, 1.0, "roughness constant (Eq. 1)"),
    _key("nu", "cycle/m", 0.0, 100.0, "correlation constant (Eq. 1)"),
)

# The vertical path from the runway to N' = N - F_zex (core/vertical_path.py; K_Zt of each tyre is gear.K_Zt).
VERTICAL_SPECS: dict[str, Spec] = _table(
    Spec("vertical_model", "rigid-eq4", "vertical path: Eq. 4 rigid (the paper) or tyre-spring (physical, lift-off)",
         choices=VERTICAL_MODELS),
    _key("unsprung_mass", "kg", 0.0, 1e4, "axle, wheels and oleo piston in heave (tyre-spring)", low_open=True),
    _key("strut_stiffness", "N/m", 0.0, 1e10, "oleo vertical stiffness at the static stroke (tyre-spring)",
         low_open=True),
    _key("strut_damping", "N s/m", 0.0, 1e8, "oleo linearised vertical damping (tyre-spring)"),
    _key("tyre_damping", "N s/m", 0.0, 1e7, "vertical damping of each tyre (tyre-spring)"),
)

SECTIONS: dict[str, dict[str, Spec]] = {"gear": GEAR_SPECS, "runway": RUNWAY_SPECS, "vertical": VERTICAL_SPECS}


@dataclass(frozen=True)
class GearParameters:
    """Resolved coefficients of Eqs 7-25 in SI units, named by the paper's symbols."""

    m: float  # kg
    N: float  # N, static vertical reaction (N' = N - F_zex in Eq. 25)
    I: float  # kg m^2, yaw inertia about the gear vertical axis = I_cg + m L_cg^2
    I_P: float  # kg m^2
    I_alpha: float  # kg m^2
    K_S: float  # N/m
    K_theta: float  # N m/rad = I (Omega omega_S)^2
    C_S: float  # N s/m
    C_theta: float  # N m s/rad
    C_Sh: float  # N m s/rad
    C_alpha: float  # N m s/rad
    K_alpha: float  # N m/rad
    L: float  # m
    L_cg: float  # m
    R: float  # m
    gamma: float  # rad
    mu_r: float  # -
    K_Delta: float  # N/m
    C_Delta: float  # N s/m
    K_psi: float  # N m/rad
    C_psi: float  # N m s/rad
    C1: float  # s
    C: float  # rad/N
    K_Zt: float  # N/m
    L_aw: float  # m
    S_y: float  # m
    theta_fp: float  # rad

    def as_dict(self) -> dict[str, float]:
        return asdict(self)

    def with_changes(self, **changes: float) -> GearParameters:
        """A copy with some coefficients replaced (for studies and calibrated presets)."""
        unknown = set(changes) - {f.name for f in fields(self)}
        if unknown:
            raise ParameterError(f"unknown resolved parameter(s): {', '.join(sorted(unknown))}")
        return replace(self, **changes)

    @property
    def lateral_frequency(self) -> float:
        """omega_S = sqrt(K_S/m) [rad/s], uncoupled strut lateral frequency (Nomenclature)."""
        return math.sqrt(self.K_S / self.m)

    @property
    def torsional_frequency(self) -> float:
        """omega_theta = sqrt(K_theta/I) [rad/s], uncoupled torsional frequency (Nomenclature)."""
        return math.sqrt(self.K_theta / self.I)


@dataclass(frozen=True)
class RunwayParameters:
    """Runway-side parameters: track spacing, PSD constants (Eq. 1) and the Eq. 4 nose load."""

    S_y: float  # m
    omega_o: float  # cycle/m
    N_ng: float  # N
    eta_rc: float  # m
    nu: float  # cycle/m


@dataclass(frozen=True)
class ParameterSet:
    gear: GearParameters
    runway: RunwayParameters
    vertical: VerticalParameters  # the vertical path (core/vertical_path.py)
    source: str  # where it was loaded from


def validate(document: Any, source: str = "<mapping>") -> dict[str, dict[str, Any]]:
    """Check a parsed parameter document: exact key sets, numbers, finite, within range."""
    if not isinstance(document, Mapping):
        raise ParameterError(f"{source}: expected a mapping with sections {sorted(SECTIONS)}")
    extra = set(document) - set(SECTIONS)
    if extra:
        raise ParameterError(f"{source}: unknown section(s) {sorted(extra)}; allowed {sorted(SECTIONS)}")
    checked: dict[str, dict[str, Any]] = {}
    for section, specs in SECTIONS.items():
        values = document.get(section)
        if not isinstance(values, Mapping):
            raise ParameterError(f"{source}: missing section '{section}:'")
        unknown = set(values) - set(specs)
        if unknown:
            key = sorted(unknown)[0]
            raise ParameterError(
                f"{source}: unknown key {section}.{key}; allowed keys: {', '.join(specs)}"
            )
        missing = [k for k in specs if k not in values]
        if missing:
            key = missing[0]
            spec = specs[key]
            raise ParameterError(
                f"{source}: missing key {section}.{key} ({spec.description}, {spec.range_text()})"
            )
        checked[section] = {k: spec.check(values[k], f"{section}.{k}") for k, spec in specs.items()}
    return checked


def resolve(document: Any, source: str = "<mapping>") -> ParameterSet:
    """Validate and convert the input document to resolved coefficients (docs/parameters.md).

    Damping ratios become coefficients of the uncoupled modes: C = 2 zeta sqrt(K J), with J the
    mass or inertia of that mode. I = I_cg + m L_cg^2 (parallel axes), K_theta = I (Omega
    omega_S)^2 with omega_S = sqrt(K_S/m).
    """
    values = validate(document, source)
    g, r = values["gear"], values["runway"]
    inertia = g["I_cg"] + g["m"] * g["L_cg"] ** 2
    omega_s = math.sqrt(g["K_S"] / g["m"])
    k_theta = inertia * (g["Omega"] * omega_s) ** 2
    gear = GearParameters(
        m=g["m"],
        N=g["N"],
        I=inertia,
        I_P=g["I_P"],
        I_alpha=g["I_alpha"],
        K_S=g["K_S"],
        K_theta=k_theta,
        C_S=2.0 * g["zeta_S"] * math.sqrt(g["K_S"] * g["m"]),
        C_theta=2.0 * g["zeta_theta"] * math.sqrt(k_theta * inertia),
        C_Sh=g["C_Sh"],
        C_alpha=2.0 * g["zeta_alpha"] * math.sqrt(g["K_alpha"] * g["I_alpha"]),
        K_alpha=g["K_alpha"],
        L=g["L"],
        L_cg=g["L_cg"],
        R=g["R"],
        gamma=g["gamma"],
        mu_r=g["mu_r"],
        K_Delta=g["K_Delta"],
        C_Delta=g["C_Delta"],
        K_psi=g["K_psi"],
        C_psi=g["C_psi"],
        C1=g["C1"],
        C=g["C"],
        K_Zt=g["K_Zt"],
        L_aw=g["L_aw"],
        S_y=r["S_y"],
        theta_fp=g["theta_fp"],
    )
    v = values["vertical"]
    if v["vertical_model"] == "tyre-spring" and not g["K_Zt"] > 0:
        raise ParameterError(f"{source}: gear.K_Zt = {g['K_Zt']!r} N/m must be > 0 with vertical.vertical_model "
                             "'tyre-spring' (the tyre's vertical stiffness carries the load)")
    vertical = VerticalParameters(static_load=g["N"], tyre_stiffness=g["K_Zt"], **v)
    if vertical.vertical_model == "tyre-spring" and not vertical.sprung_mass > 0:
        raise ParameterError(f"{source}: vertical.unsprung_mass = {v['unsprung_mass']!r} kg must be below "
                             f"gear.N / g = {g['N'] / 9.80665:g} kg (the sprung mass is the rest of the load)")
    return ParameterSet(gear=gear, runway=RunwayParameters(**r), vertical=vertical, source=source)


def load(path: str | Path) -> ParameterSet:
    """Read, validate and resolve a parameter file; every failure is a one-line ParameterError."""
    return resolve(read_document(path), source=str(path))


def read_document(path: str | Path) -> Any:
    """The parsed (not yet validated) parameter file; a read or YAML failure is a one-line ParameterError."""
    file = Path(path)
    try:
        text = file.read_text(encoding="utf-8")
    except OSError as exc:
        raise ParameterError(f"cannot read parameter file {file}: {exc.strerror}") from None
    try:
        document = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" line {mark.line + 1}" if mark is not None else ""
        raise ParameterError(f"{file}:{where} is not valid YAML") from None
    return document
