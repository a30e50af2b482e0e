"""Runway roughness and the excitation it produces on the nose gear.

Paper Sections II-III:

* Eq. 1  one-sided spatial PSD  P(w) = eta_rc / (w^2 + nu^2) for 0 <= w <= w_o, 0 above
         (w in cycle/m, P in m^2/(cycle/m)).
* Eq. 2  a track profile as a finite sum of random-phase cosines
         Z(x) = sum_i A_i cos(2 pi w_i x + phi_i).
* Eq. 3  the profile seen in time; here it is sampled at the distance travelled x(t),
         which is exact for a speed ramp (Eq. 3 as printed, V*t, is exact only at constant V).
* Eq. 4  vertical excitation F_zex = (N_ng / g) * Zdd, with Zdd = V^2 Z''(x) + Vdot Z'(x).
* Eq. 5  roll moment M_alpha_ex = K_alpha * alpha_ex.
* Eq. 6  roll excitation angle alpha_ex = atan((Z_i - Z_k) / S_y).

A runway is a RunwayProfile: two tracks S_y apart, each anything that gives (Z, Z', Z'') at a
distance (the Track protocol): a synthesised sum of cosines (TrackProfile, Eq. 2, from the
paper's classes, ISO 8608 or Houbolt: roughness_classes.py, independent or isotropic tracks:
isotropic.py) or a measured profile resampled on a grid (sampled_track.SampledTrack, read from
files by runway_files.py). Modelling choices and their reasons are in docs/runway.md. SI units
throughout; numpy only (scipy.special only for isotropic tracks).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Literal, Protocol, get_args

import numpy as np
from numpy.typing import ArrayLike

from .roughness_classes import ISO8608_LETTERS

AmplitudeScaling = Literal["consistent", "literal"]
FrequencySpacing = Literal["jittered", "midpoint"]
TrackCorrelation = Literal["independent", "isotropic"]
#: The names TrackCorrelation takes, for the command lines and checks (one place).
TRACK_CORRELATIONS: tuple[str, ...] = get_args(TrackCorrelation)

#: Default number of sinusoids per track (bin width w_o / 1000 = 0.002 cycle/m at w_o = 2).
DEFAULT_COMPONENTS: int = 1000

#: Upper bound on (samples x components) held in memory at once by TrackProfile.
_MAX_ELEMENTS_PER_CHUNK: int = 4_000_000

#: The paper's runway classes: name -> (roughness eta_rc [m], correlation nu [cycle/m]).
#: "correlated"/"uncorrelated" follow the paper's wording (nu = 0.5 is called correlated),
#: although a larger nu means a shorter correlation length (see docs/runway.md).
RUNWAY_CLASSES: dict[str, tuple[float, float]] = {
    "smooth-correlated": (1e-6, 0.5),
    "smooth-uncorrelated": (1e-6, 0.1),
    "moderately-rough-correlated": (1e-5, 0.5),
    "rough-correlated": (0.5e-4, 0.5),
    "rough-uncorrelated": (0.5e-4, 0.1),
    "none": (0.0, 0.0),
}


class Spectrum(Protocol):
    """A one-sided track PSD [m^2/(cycle/m)] band-limited to cutoff [cycle/m] (Eq. 1 or a power law)."""

    cutoff: float

    def density(self, spatial_frequency: ArrayLike) -> np.ndarray: ...

    def isotropic_coherence(self, spatial_frequency: ArrayLike, separation: float) -> np.ndarray: ...


class Track(Protocol):
    """One wheel track: elevation, slope and curvature along the distance x [m]."""

    @property
    def highest_frequency(self) -> float:
        """Highest spatial frequency it contains [cycle/m] (sets the tabulation step)."""
        ...

    @property
    def length(self) -> float:
        """Distance [m] over which it is defined (math.inf for a synthesised track)."""
        ...

    def evaluate(self, x: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...


def _require(condition: bool, field: str, unit: str, allowed: str, value: object) -> None:
    """Raise ValueError naming the field, its unit and the allowed range unless condition holds."""
    if not condition:
        raise ValueError(f"{field} [{unit}] must be {allowed}, got {value!r}")


def _finite(value: float) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and math.isfinite(value)


@dataclass(frozen=True)
class RoughnessPSD:
    """One-sided spatial PSD of the runway elevation, paper Eq. 1.

    P(w) = roughness / (w^2 + correlation^2) for 0 <= w <= cutoff, 0 otherwise, so that the
    profile variance is the integral of P over [0, cutoff] (see variance()).
    """

    roughness: float  # eta_rc [m]
    correlation: float  # nu [cycle/m]
    cutoff: float  # w_o [cycle/m]

    def __post_init__(self) -> None:
        _require(_finite(self.roughness) and self.roughness >= 0,
                 "roughness", "m", "finite and >= 0", self.roughness)
        if self.roughness == 0:
            _require(_finite(self.correlation) and self.correlation >= 0, "correlation",
                     "cycle/m", "finite and >= 0 (0 only with roughness 0)", self.correlation)
        else:
            _require(_finite(self.correlation) and self.correlation > 0, "correlation",
                     "cycle/m", "finite and > 0 when roughness > 0", self.correlation)
        _require(_finite(self.cutoff) and self.cutoff > 0,
                 "cutoff", "cycle/m", "finite and > 0", self.cutoff)

    def density(self, spatial_frequency: ArrayLike) -> np.ndarray:
        """P(w) [m^2/(cycle/m)] of Eq. 1; 0 above the cut-off and (one-sided) for w < 0."""
        w = np.asarray(spatial_frequency, dtype=float)
        if self.roughness == 0:
            return np.zeros_like(w)
        inside = (w >= 0) & (w <= self.cutoff)
        return np.where(inside, self.roughness / (w * w + self.correlation**2), 0.0)

    def variance(self) -> float:
        """Elevation variance [m^2] = integral_0^w_o P dw = (eta_rc / nu) atan(w_o / nu)."""
        if self.roughness == 0:
            return 0.0
        nu = self.correlation
        return self.roughness / nu * math.atan(self.cutoff / nu)

    def slope_variance(self) -> float:
        """Variance of dZ/dx [-] = integral_0^w_o (2 pi w)^2 P dw (analytic)."""
        if self.roughness == 0:
            return 0.0
        nu, wo = self.correlation, self.cutoff
        return (2 * math.pi) ** 2 * self.roughness * (wo - nu * math.atan(wo / nu))

    def curvature_variance(self) -> float:
        """Variance of d^2Z/dx^2 [1/m^2] = integral_0^w_o (2 pi w)^4 P dw (analytic).

        Dominated by the cut-off: ~ (2 pi)^4 eta_rc w_o^3 / 3 for w_o >> nu.
        """
        if self.roughness == 0:
            return 0.0
        nu, wo = self.correlation, self.cutoff
        moment = wo**3 / 3 - nu**2 * wo + nu**3 * math.atan(wo / nu)
        return (2 * math.pi) ** 4 * self.roughness * moment

    def isotropic_coherence(self, spatial_frequency: ArrayLike, separation: float) -> np.ndarray:
        """Coherence of two tracks `separation` m apart on an isotropic surface with this PSD (isotropic.py)."""
        from .isotropic import bessel_coherence

        return bessel_coherence(np.asarray(spatial_frequency, dtype=float), separation, self.correlation)


@dataclass(frozen=True, eq=False)
class TrackProfile:
    """One wheel track: Z(x) = sum_i A_i cos(2 pi w_i x + phi_i), Eq. 2 with N components.

    The arrays are stored as read-only float copies. Evaluation is chunked over x so that no
    more than about 4e6 (samples x components) elements are held at once.
    """

    spatial_frequency: np.ndarray  # w_i [cycle/m]
    amplitude: np.ndarray  # A_i [m]
    phase: np.ndarray  # phi_i [rad], synthesised in [-pi, pi)

    def __post_init__(self) -> None:
        for name in ("spatial_frequency", "amplitude", "phase"):
            array = np.array(getattr(self, name), dtype=float)
            _require(array.ndim == 1 and bool(np.all(np.isfinite(array))),
                     name, {"spatial_frequency": "cycle/m", "amplitude": "m",
                            "phase": "rad"}[name], "a finite 1-D array", array.shape)
            array.setflags(write=False)
            object.__setattr__(self, name, array)
        _require(self.amplitude.shape == self.spatial_frequency.shape == self.phase.shape,
                 "amplitude/phase", "-", "the same length as spatial_frequency",
                 (self.amplitude.size, self.phase.size, self.spatial_frequency.size))
        _require(bool(np.all(self.spatial_frequency >= 0)), "spatial_frequency", "cycle/m",
                 ">= 0", float(self.spatial_frequency.min(initial=0.0)))

    @property
    def n_components(self) -> int:
        return int(self.spatial_frequency.size)

    @property
    def highest_frequency(self) -> float:
        """max w_i [cycle/m]."""
        return float(self.spatial_frequency.max(initial=0.0))

    @property
    def length(self) -> float:
        """A sum of cosines is defined for every x."""
        return math.inf

    def _wavenumber(self) -> np.ndarray:
        """k_i = 2 pi w_i [rad/m]."""
        return 2 * np.pi * self.spatial_frequency

    def _phase_chunks(self, flat_x: np.ndarray) -> Iterator[tuple[slice, np.ndarray]]:
        """Yield (slice of flat_x, k_i x + phi_i of shape (chunk, N)) with bounded memory."""
        rows = max(1, _MAX_ELEMENTS_PER_CHUNK // max(self.n_components, 1))
        wavenumber = self._wavenumber()
        for start in range(0, flat_x.size, rows):
            rows_slice = slice(start, start + rows)
            argument = np.multiply.outer(flat_x[rows_slice], wavenumber)
            argument += self.phase
            yield rows_slice, argument

    def elevation(self, x: ArrayLike) -> np.ndarray:
        """Z(x) [m] (Eq. 2) at distances x [m] of any shape."""
        flat = np.asarray(x, dtype=float).ravel()
        z = np.empty_like(flat)
        for rows, argument in self._phase_chunks(flat):
            z[rows] = np.cos(argument) @ self.amplitude
        return z.reshape(np.shape(x))

    def slope(self, x: ArrayLike) -> np.ndarray:
        """dZ/dx [-] = -sum_i A_i k_i sin(k_i x + phi_i), analytic."""
        flat = np.asarray(x, dtype=float).ravel()
        dz = np.empty_like(flat)
        weights = -self.amplitude * self._wavenumber()
        for rows, argument in self._phase_chunks(flat):
            dz[rows] = np.sin(argument) @ weights
        return dz.reshape(np.shape(x))

    def curvature(self, x: ArrayLike) -> np.ndarray:
        """d^2Z/dx^2 [1/m] = -sum_i A_i k_i^2 cos(k_i x + phi_i), analytic."""
        flat = np.asarray(x, dtype=float).ravel()
        d2z = np.empty_like(flat)
        weights = -self.amplitude * self._wavenumber() ** 2
        for rows, argument in self._phase_chunks(flat):
            d2z[rows] = np.cos(argument) @ weights
        return d2z.reshape(np.shape(x))

    def evaluate(self, x: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(Z [m], Z' [-], Z'' [1/m]) at x in one pass sharing cos and sin."""
        flat = np.asarray(x, dtype=float).ravel()
        z, dz, d2z = np.empty_like(flat), np.empty_like(flat), np.empty_like(flat)
        wavenumber = self._wavenumber()
        slope_weights = -self.amplitude * wavenumber
        curvature_weights = -self.amplitude * wavenumber**2
        for rows, argument in self._phase_chunks(flat):
            cosine = np.cos(argument)
            z[rows] = cosine @ self.amplitude
            d2z[rows] = cosine @ curvature_weights
            np.sin(argument, out=argument)
            dz[rows] = argument @ slope_weights
        shape = np.shape(x)
        return z.reshape(shape), dz.reshape(shape), d2z.reshape(shape)


def synthesise_track(
    psd: Spectrum,
    n_components: int,
    rng: np.random.Generator,
    amplitude_scaling: AmplitudeScaling = "consistent",
    frequency_spacing: FrequencySpacing = "jittered",
) -> TrackProfile:
    """Draw one track profile (Eq. 2) with n_components sinusoids over [0, w_o].

    The band [0, w_o] is cut into n_components bins of width dw = w_o / n_components.
    frequency_spacing: "jittered" draws w_i uniformly inside bin i (no 1/dw spatial period);
    "midpoint" uses w_i = (i - 1/2) dw.
    amplitude_scaling: "consistent" uses A_i = sqrt(2 P(w_i) dw) so that the variance
    sum A_i^2 / 2 -> integral P dw for any n_components; "literal" uses A_i = sqrt(P(w_i))
    exactly as Eq. 2 is printed, whose variance is about n_components / (2 w_o) times larger.
    Phases are uniform in [-pi, pi) as in the paper.
    """
    _require(isinstance(n_components, (int, np.integer)) and n_components >= 1,
             "n_components", "-", "an integer >= 1", n_components)
    _require(amplitude_scaling in ("consistent", "literal"), "amplitude_scaling", "-",
             "'consistent' or 'literal'", amplitude_scaling)
    _require(frequency_spacing in ("jittered", "midpoint"), "frequency_spacing", "-",
             "'jittered' or 'midpoint'", frequency_spacing)
    bin_width = psd.cutoff / n_components
    lower_edges = bin_width * np.arange(n_components)
    if frequency_spacing == "jittered":
        offsets = rng.uniform(0.0, 1.0, n_components)
    else:
        offsets = np.full(n_components, 0.5)
    frequency = lower_edges + offsets * bin_width
    density = psd.density(frequency)
    if amplitude_scaling == "consistent":
        amplitude = np.sqrt(2.0 * density * bin_width)
    else:
        amplitude = np.sqrt(density)
    phase = rng.uniform(-np.pi, np.pi, n_components)
    return TrackProfile(spatial_frequency=frequency, amplitude=amplitude, phase=phase)


@dataclass(frozen=True, eq=False)
class RunwayProfile:
    """A two-track elevation profile over distance: the runway of every front end.

    left/right are the tracks of wheels i and k, S_y apart (Eq. 6); either synthesised (from_seed)
    or measured (runway_files.MeasuredProfile.runway_profile). `length` is where both are defined.
    """

    left: Track  # track of wheel i, Z_i in Eq. 6
    right: Track  # track of wheel k, Z_k in Eq. 6
    track_spacing: float  # S_y [m]

    def __post_init__(self) -> None:
        _require(_finite(self.track_spacing) and self.track_spacing > 0,
                 "track_spacing", "m", "finite and > 0", self.track_spacing)

    @property
    def length(self) -> float:
        """Distance [m] from x = 0 over which both tracks are defined (math.inf if synthesised)."""
        return min(self.left.length, self.right.length)

    @property
    def highest_frequency(self) -> float:
        """Highest spatial frequency of either track [cycle/m]."""
        return max(self.left.highest_frequency, self.right.highest_frequency)

    def require_length(self, distance: float, what: str = "the run") -> None:
        """ValueError unless the profile covers [0, distance] m: a run never extrapolates a file."""
        if not distance <= self.length:
            raise ValueError(f"runway profile is {self.length:g} m long, {what} needs {distance:g} m "
                             f"(use a longer file or the file's loop/mirror extension)")

    @classmethod
    def from_seed(
        cls,
        psd: Spectrum,
        track_spacing: float,
        seed: int,
        n_components: int = DEFAULT_COMPONENTS,
        amplitude_scaling: AmplitudeScaling = "consistent",
        frequency_spacing: FrequencySpacing = "jittered",
        tracks: TrackCorrelation = "independent",
    ) -> RunwayProfile:
        """Left and right tracks from two independent child streams of default_rng(seed).

        tracks="independent": each track its own draw (the paper's "ith and kth random profiles").
        tracks="isotropic": the right track shares the left track's frequencies and is, component
        by component, gamma(w_i) times the left one plus sqrt(1 - gamma^2) of an independent one,
        gamma the coherence of an isotropic surface at S_y (isotropic.py); its phases come from the
        right stream.
        """
        _require(isinstance(seed, (int, np.integer)) and not isinstance(seed, bool)
                 and seed >= 0, "seed", "-", "an integer >= 0", seed)
        _require(tracks in TRACK_CORRELATIONS, "tracks", "-", " or ".join(map(repr, TRACK_CORRELATIONS)), tracks)
        left_rng, right_rng = np.random.default_rng(seed).spawn(2)
        left = synthesise_track(psd, n_components, left_rng, amplitude_scaling,
                                frequency_spacing)
        if tracks == "independent":
            right = synthesise_track(psd, n_components, right_rng, amplitude_scaling,
                                     frequency_spacing)
        else:
            from .isotropic import combine_tracks

            _require(_finite(track_spacing) and track_spacing > 0, "track_spacing", "m", "finite and > 0",
                     track_spacing)
            coherence = psd.isotropic_coherence(left.spatial_frequency, track_spacing)
            own_phase = right_rng.uniform(-np.pi, np.pi, left.n_components)
            gain, phase = combine_tracks(coherence, left.phase, own_phase)
            right = TrackProfile(spatial_frequency=left.spatial_frequency, amplitude=left.amplitude * gain,
                                 phase=phase)
        return cls(left=left, right=right, track_spacing=track_spacing)


#: The name this type had while runways were synthesised only (kept for existing callers).
RunwayRealisation = RunwayProfile


@dataclass(frozen=True, eq=False)
class ExcitationSample:
    """Runway excitation at the sampled instants; every array has the broadcast input shape."""

    left_elevation: np.ndarray  # Z_i [m]
    right_elevation: np.ndarray  # Z_k [m]
    roll_excitation_angle: np.ndarray  # alpha_ex [rad], Eq. 6
    roll_moment: np.ndarray  # M_alpha_ex [N m], Eq. 5
    vertical_acceleration: np.ndarray  # Zdd of the contact line [m/s^2]
    vertical_force: np.ndarray  # F_zex [N], Eq. 4
    wheel_unloaded: np.ndarray  # bool: N - F_zex <= 0, model outside its validity


def excitation(
    runway: RunwayProfile,
    distance: ArrayLike,
    speed: ArrayLike,
    acceleration: ArrayLike,
    roll_stiffness: float,
    static_load: float,
    nose_load: float | None = None,
    g: float = 9.80665,
) -> ExcitationSample:
    """Eqs. 4-6 at distance travelled x [m], speed V [m/s], acceleration Vdot [m/s^2].

    The contact line follows Z = (Z_i + Z_k) / 2, so Zdd = d^2/dt^2 Z(x(t)) = V^2 Z'' + Vdot Z'.
    F_zex = (N_ng / g) Zdd (Eq. 4) with N_ng = nose_load, defaulting to static_load (the nose
    gear carries the nose load). alpha_ex = atan((Z_i - Z_k) / S_y) (Eq. 6) and
    M_alpha_ex = K_alpha alpha_ex (Eq. 5). wheel_unloaded flags N' = N - F_zex <= 0.
    """
    x, v, vdot = np.broadcast_arrays(*(np.asarray(a, dtype=float)
                                       for a in (distance, speed, acceleration)))
    _require(bool(np.all(np.isfinite(x))), "distance", "m", "finite", "non-finite values")
    _require(bool(np.all(np.isfinite(v)) and np.all(v >= 0)), "speed", "m/s",
             "finite and >= 0", float(np.min(v, initial=0.0)))
    _require(bool(np.all(np.isfinite(vdot))), "acceleration", "m/s^2", "finite",
             "non-finite values")
    _require(_finite(roll_stiffness) and roll_stiffness >= 0, "roll_stiffness", "N m/rad",
             "finite and >= 0", roll_stiffness)
    _require(_finite(static_load) and static_load > 0, "static_load", "N",
             "finite and > 0", static_load)
    nose_load = static_load if nose_load is None else nose_load
    _require(_finite(nose_load) and nose_load > 0, "nose_load", "N", "finite and > 0",
             nose_load)
    _require(_finite(g) and g > 0, "g", "m/s^2", "finite and > 0", g)
    if x.size:
        _require(bool(x.min() >= 0), "distance", "m", ">= 0", float(x.min()))
        runway.require_length(float(x.max()), "the distance travelled")

    z_left, dz_left, d2z_left = runway.left.evaluate(x)
    z_right, dz_right, d2z_right = runway.right.evaluate(x)
    slope = 0.5 * (dz_left + dz_right)
    curvature = 0.5 * (d2z_left + d2z_right)
    vertical_acceleration = v**2 * curvature + vdot * slope
    vertical_force = nose_load / g * vertical_acceleration
    roll_angle = np.arctan((z_left - z_right) / runway.track_spacing)
    return ExcitationSample(
        left_elevation=z_left,
        right_elevation=z_right,
        roll_excitation_angle=roll_angle,
        roll_moment=roll_stiffness * roll_angle,
        vertical_acceleration=vertical_acceleration,
        vertical_force=vertical_force,
        wheel_unloaded=static_load - vertical_force <= 0,
    )


@dataclass(frozen=True)
class SpeedRamp:
    """Speed schedule: hold start_speed for hold_before, ramp at rate to end_speed, then hold.

    Times t [s] are measured from 0 (t >= 0); x(0) = 0.
    """

    start_speed: float  # [m/s]
    end_speed: float  # [m/s]
    rate: float  # signed [m/s^2]; nonzero with the sign of end - start unless start == end
    hold_before: float = 0.0  # [s] at start_speed before the ramp

    def __post_init__(self) -> None:
        _require(_finite(self.start_speed) and self.start_speed >= 0, "start_speed", "m/s",
                 "finite and >= 0", self.start_speed)
        _require(_finite(self.end_speed) and self.end_speed >= 0, "end_speed", "m/s",
                 "finite and >= 0", self.end_speed)
        _require(_finite(self.hold_before) and self.hold_before >= 0, "hold_before", "s",
                 "finite and >= 0", self.hold_before)
        _require(_finite(self.rate), "rate", "m/s^2", "finite", self.rate)
        change = self.end_speed - self.start_speed
        if change != 0:
            _require(self.rate * change > 0, "rate", "m/s^2",
                     f"nonzero with the sign of end_speed - start_speed ({change:+g} m/s)",
                     self.rate)

    @classmethod
    def constant(cls, speed: float) -> SpeedRamp:
        """A constant speed [m/s] for all t."""
        return cls(start_speed=speed, end_speed=speed, rate=0.0)

    def ramp_duration(self) -> float:
        """Duration of the ramp [s] (0 when start_speed == end_speed)."""
        change = self.end_speed - self.start_speed
        return 0.0 if change == 0 else change / self.rate

    def duration(self) -> float:
        """Time [s] to the end of the ramp (hold included), as SpeedProfile.duration."""
        return self.hold_before + self.ramp_duration()

    def _times(self, t: ArrayLike) -> tuple[np.ndarray, float, float]:
        time = np.asarray(t, dtype=float)
        _require(bool(np.all(np.isfinite(time)) and np.all(time >= 0)), "t", "s",
                 "finite and >= 0", float(np.min(time, initial=0.0)))
        ramp_start = self.hold_before
        return time, ramp_start, ramp_start + self.ramp_duration()

    def speed(self, t: ArrayLike) -> np.ndarray:
        """V(t) [m/s]."""
        time, ramp_start, ramp_end = self._times(t)
        ramping = self.start_speed + self.rate * (time - ramp_start)
        return np.where(time < ramp_start, self.start_speed,
                        np.where(time < ramp_end, ramping, self.end_speed))

    def acceleration(self, t: ArrayLike) -> np.ndarray:
        """Vdot(t) [m/s^2]: rate on [ramp start, ramp end), 0 outside."""
        time, ramp_start, ramp_end = self._times(t)
        return np.where((time >= ramp_start) & (time < ramp_end), self.rate, 0.0)

    def distance(self, t: ArrayLike) -> np.ndarray:
        """x(t) = integral_0^t V dt [m], piecewise quadratic (exact)."""
        time, ramp_start, ramp_end = self._times(t)
        x_ramp_start = self.start_speed * ramp_start
        x_ramp_end = x_ramp_start + 0.5 * (self.start_speed + self.end_speed) * (
            ramp_end - ramp_start)
        tau = np.clip(time - ramp_start, 0.0, ramp_end - ramp_start)
        ramping = x_ramp_start + self.start_speed * tau + 0.5 * self.rate * tau**2
        return np.where(time < ramp_start, self.start_speed * time,
                        np.where(time < ramp_end, ramping,
                                 x_ramp_end + self.end_speed * (time - ramp_end)))


#: Every runway class name: the paper's (RUNWAY_CLASSES), ISO 8608 A-H and Houbolt's.
RUNWAY_CLASS_NAMES: tuple[str, ...] = (*RUNWAY_CLASSES, *(f"iso8608-{letter}" for letter in ISO8608_LETTERS), "houbolt")


def psd_for_class(name: str, cutoff: float) -> Spectrum:
    """The track PSD of a runway class (RUNWAY_CLASS_NAMES) with cut-off w_o [cycle/m].

    The paper's classes give RoughnessPSD (Eq. 1); iso8608-A ... iso8608-H and houbolt give
    roughness_classes.PowerLawPSD (G ~ n^-2, docs/runway.md)."""
    from . import roughness_classes

    if name in RUNWAY_CLASSES:
        roughness, correlation = RUNWAY_CLASSES[name]
        return RoughnessPSD(roughness=roughness, correlation=correlation, cutoff=cutoff)
    if name.startswith("iso8608-") and name[-1:] in roughness_classes.ISO8608_LETTERS and len(name) == 9:
        return roughness_classes.iso8608_psd(name[-1], cutoff)
    if name == "houbolt":
        return roughness_classes.houbolt_psd(cutoff)
    raise ValueError(f"runway class {name!r} is unknown; valid names: {', '.join(RUNWAY_CLASS_NAMES)}")
