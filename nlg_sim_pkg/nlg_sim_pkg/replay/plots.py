"""The derived views of a replay, in the units a landing-gear engineer reads: which fields of which
topic, scaled how, named and coloured how; the phase plane of y against ẏ; the runway profile.

The raw fields stay untouched under their topic (``/gear/state/lateral_deflection`` in m); the
views below live under ``/plots`` and are what the blueprint shows.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..nodes.interfaces import EXCITATION_TOPIC, STATE_TOPIC

GEAR, EXCITATION = STATE_TOPIC, EXCITATION_TOPIC
DEG = 180.0 / np.pi


@dataclass(frozen=True)
class Derived:
    entity: str  # under /plots
    topic: str
    field: str
    scale: float
    label: str  # series name with its unit, as the legend shows it
    color: tuple[int, int, int]
    panel: str  # views sharing a panel name share a time-series panel
    width: float = 1.5  # line width [ui points]


# The five DOFs (one panel each: their magnitudes differ), lateral acceleration, speed, excitation.
DERIVED = (
    Derived("/plots/dof/y", GEAR, "lateral_deflection", 1e3, "y strut lateral deflection [mm]", (31, 119, 180), "y [mm]"),
    Derived("/plots/dof/theta", GEAR, "yaw_angle", DEG, "θ yaw (swivel) angle [deg]", (214, 39, 40), "θ [deg]"),
    Derived("/plots/dof/alpha", GEAR, "roll_angle", DEG, "α wheel roll [deg]", (44, 160, 44), "α [deg]"),
    Derived("/plots/dof/Delta", GEAR, "tire_lateral_deflection", 1e3, "Δ tire lateral deflection [mm]", (148, 103, 189), "Δ [mm]"),
    Derived("/plots/dof/psi", GEAR, "tire_twist", DEG, "ψ tire twist [deg]", (140, 86, 75), "ψ [deg]"),
    # the strut wider (drawn under), the hub thin and near-white (drawn over): the hub's motion is
    # the smaller one, so on top it stays visible (a grey hub line under the strut's hid in it).
    # The viewer draws a panel's series in entity-path order, hence "wheel_hub" after "strut".
    Derived("/plots/lateral_acceleration/strut", GEAR, "lateral_acceleration", 1.0, "ÿ strut [m/s²]", (255, 127, 14), "lateral acceleration [m/s²]", 2.2),
    Derived("/plots/lateral_acceleration/wheel_hub", GEAR, "hub_lateral_acceleration", 1.0, "wheel hub [m/s²]", (235, 235, 235), "lateral acceleration [m/s²]", 1.0),
    Derived("/plots/speed", GEAR, "speed", 3.6, "V taxi speed [km/h]", (23, 190, 207), "speed [km/h]"),
    Derived("/plots/excitation/roll_moment", EXCITATION, "roll_moment", 1e-3, "M_αex roll moment [kN·m]", (188, 189, 34), "roll excitation M_αex [kN·m]"),
    Derived("/plots/excitation/vertical_force", EXCITATION, "vertical_force", 1e-3, "F_zex vertical force [kN]", (227, 119, 194), "vertical excitation F_zex [kN]"),
)

# The derived series of a topic's table are sent as one entity, a series each (as the raw table
# is: Rerun stores a row id and the time per row and entity, so ten one-series entities cost
# three times one entity of ten), under ``TABLE_ENTITY[topic]``; each Overview panel shows its
# own series of it (``visible_series``).  A series of scale 1 (ÿ of the strut and of the hub, in
# m/s² as recorded) is the raw field itself: it is not sent again, its panel shows the raw
# table's series, styled as a derived one.  A derived field that is not in its topic's table
# (a field that comes and goes) stays an entity of its own, ``Derived.entity``.
TABLE_ENTITY = {GEAR: "/plots/gear", EXCITATION: "/plots/excitation"}


def table_views(topic: str, names: list[str]) -> tuple[list[Derived], list[Derived]]:
    """The derived series of ``topic`` whose fields are in its table (``names``): (the scaled
    ones, sent as the series of ``TABLE_ENTITY[topic]`` in this order; the unscaled ones, shown
    from the raw table)."""
    have = set(names)
    mine = [d for d in DERIVED if d.topic == topic and d.field in have]
    return [d for d in mine if d.scale != 1.0], [d for d in mine if d.scale == 1.0]


def line_style(d: Derived, run_color: tuple[int, int, int] | None, run_label: str) -> tuple[str, tuple[int, int, int], float]:
    """(legend name, colour, width) of a derived series: its own for one run; with several runs
    the run's colour (the hub line a lighter shade of it) and the run named."""
    if run_color is None:
        return d.label, d.color, d.width
    color = tuple(int(c + 0.55 * (255 - c)) for c in run_color) if d.field == "hub_lateral_acceleration" else run_color
    # a panel of one quantity names it in its title: its symbol will do ("θ · damper_on"); each
    # series of an entity needs a name of its own (the viewer shows one line of equal names)
    shared = sum(e.panel == d.panel for e in DERIVED) > 1
    quantity = d.label.split(" [")[0] if shared else d.label.split(" ")[0]
    return f"{quantity} · {run_label}", color, d.width  # type: ignore[return-value]


PHASE = "/plots/phase_plane"
PHASE_TRAIL_CYCLES = 4.0  # the phase plane shows the last 4 periods of the dominant mode before the time cursor
PHASE_TRAIL_MIN_SAMPLES = 50  # ... and at least 50 state samples (a sparse recording, e.g. 76 Hz states of a faster θ)
PHASE_POINTS_PER_CYCLE = 60  # trail resolution: samples kept per period (a smooth line, bounded memory)
PEAKS = "/plots/peak_vs_speed"
PEAK_BIN_KMH = 2.0  # speed bins of the peak-vs-speed envelope
PEAK_MIN_SPAN_KMH = 10.0  # a run whose speed spans less is no ramp: no peak-vs-speed view
AXIS_MARGIN = 0.08  # fraction of the data's span added above and below a time-series panel's range
PROFILE = "/plots/runway_profile"
PROFILE_HALF_WINDOW = 10.0  # m: the profile is shown from 10 m behind to 10 m ahead of the wheels
PROFILE_WINDOW_POINTS = 400  # points per track and window
MARKER_UPDATES = 1000  # window positions over the run (the view shows the latest at the time cursor)  # positions of the "wheels are here" marker over the whole run
LEFT_COLOR, RIGHT_COLOR, WHEEL_COLOR = (31, 119, 180), (255, 127, 14), (214, 39, 40)


def rms_angular_frequency(x: np.ndarray, x_dot: np.ndarray) -> float:
    """ω = rms(ẋ)/rms(x) [rad/s] (means removed): the frequency that gives x and ẋ/ω the same rms,
    so the phase plane of x against ẋ/ω is round on average; for a harmonic x it is its angular
    frequency.  Chosen over the strongest spectral line because it needs no sampling above
    Nyquist (a 76-Hz recording of a faster θ aliases the spectrum, not ẋ, which the gear node
    computes) and stays right for a mix of frequencies."""
    rx, rv = _rms_about_mean(x), _rms_about_mean(x_dot)
    return rv / rx if rx > 0 and rv > 0 and np.isfinite(rv / rx) else 1.0


def _rms_about_mean(x: np.ndarray) -> float:
    """sqrt(mean((x - mean(x))²)) with one temporary array (squared in place)."""
    if x.size == 0:
        return 0.0
    d = x - x.mean()
    return float(np.sqrt(np.mean(np.multiply(d, d, out=d))))


def median_step_s(sim_ns: np.ndarray) -> float:
    """The median interval of increasing times [ns], in s (0 for fewer than two)."""
    return float(np.median(np.diff(sim_ns), overwrite_input=True)) * 1e-9 if sim_ns.size > 1 else 0.0


def decimate(n: int, target: int) -> np.ndarray:
    """Indices of about ``target`` evenly spaced rows of ``n`` (all of them when fewer)."""
    step = max(1, int(np.ceil(n / max(target, 1))))
    return np.arange(0, n, step)


def nice_step(x: float) -> float:
    """The 1-2-5 step not larger than ``x`` (tick spacing)."""
    if not np.isfinite(x) or x <= 0:
        return 1.0
    e = 10.0 ** np.floor(np.log10(x))
    for m in (5.0, 2.0, 1.0):
        if m * e <= x:
            return float(m * e)
    return float(e)


def ticks(extent: float, step: float) -> list[tuple[float, str]]:
    """Tick positions k·step within ±extent (0 excluded), with their labels."""
    n = int(np.floor(extent / step + 1e-9))
    return [(k * step, f"{k * step:g}") for k in range(-n, n + 1) if k != 0]


def axis_range(values: np.ndarray, margin: float = AXIS_MARGIN) -> tuple[float, float]:
    """A panel's vertical range: the data's min..max widened by ``margin`` of the span on each
    side, so no trace is clipped; a constant signal gets ±5 % of its value (or ±1 at 0) around it."""
    finite = values[np.isfinite(values)] if values.size else values
    if finite.size == 0:
        return -1.0, 1.0
    lo, hi = float(finite.min()), float(finite.max())
    span = hi - lo
    if span <= 1e-12 * max(abs(lo), abs(hi), 1e-300):
        pad = 0.05 * abs(lo) if lo != 0 else 1.0
        return lo - pad, hi + pad
    return lo - margin * span, hi + margin * span


def peak_envelope(speed_kmh: np.ndarray, values: np.ndarray, bin_kmh: float = PEAK_BIN_KMH) -> tuple[np.ndarray, np.ndarray]:
    """max |value| in each speed bin of ``bin_kmh`` (the paper's Fig. 13 form: amplitude against
    speed along a ramp); returns the bins' centres [km/h] and maxima, empty bins left out."""
    ok = np.isfinite(speed_kmh) & np.isfinite(values)
    if not ok.any():
        return np.zeros(0), np.zeros(0)
    every = bool(ok.all())  # the usual case: no copies of the finite rows
    index = np.floor(speed_kmh / bin_kmh if every else speed_kmh[ok] / bin_kmh).astype(np.int64)
    first = int(index.min())
    peaks = np.full(int(index.max()) - first + 1, -np.inf)
    index -= first
    np.maximum.at(peaks, index, np.abs(values if every else values[ok]))
    keep = np.isfinite(peaks)
    centres = (np.arange(peaks.size) + first + 0.5) * bin_kmh
    return centres[keep], peaks[keep]
