"""The compiled kernel of the exact free-play stepping (free_play_kernel.c), loaded with ctypes.

piecewise.FreePlayStepper keeps its numpy methods as the reference; with the kernel built, its
may_leave, resolve and advance run these C loops instead (one row at a time, the same formulas;
sums in another order: results agree to rounding, tests/unit/test_free_play_kernel.py). A sweep
(sweeps.free_play_peak_sweep) runs each (runway, speed) in one C pass (CompiledKernel.run,
free_play_run): the roll input's read-back and fade (sweep_pass.h, shared with the linear kernel),
the steps with their region changes, the sample peaks, the refinement of the steps beside candidate
crests and the escape checks, chunk by chunk as the numpy sweep, with nothing held per sample.
NLG_FREE_PLAY_KERNEL selects: "numpy" the reference, "compiled" the kernel (an error if it is not
built), unset: the kernel if built, else numpy.

Why a C extension and not numba (issue 16):
* start-up: a user runs `nlg-analyze sweep` as a fresh process. numba compiles a kernel at its
  first call in every process (for a kernel of this size, seconds: not measured here) unless
  cache=True, whose cache goes next to the source (__pycache__) or, where that is read-only as in
  an installed package, into a per-user directory it must be able to write. A C library is
  compiled once, at install, and loads in well under a millisecond.
* dependencies: numba bounds numpy from above (numba 0.63.1 requires numpy < 2.4 and refuses our
  pinned 2.4.6 at import; 0.64.0 allows < 2.5, with llvmlite 0.46), so every numpy upgrade (numpy
  is pinned for ROS) waits for a numba release, and it adds a 56-MB llvmlite wheel. The C file needs
  only the compiler and Python.h, which `make setup` already requires for nlg_msgs.
* ROS 2: colcon builds an ament_python package through its setup.py, so the Extension there is
  compiled by `colcon build` (and by `pip install`, editable or not) with no extra step, and on a
  machine without a compiler the package still works on the numpy path.
* ctypes rather than the C API: the kernel works on raw arrays the stepper already holds; no
  argument parsing or reference counting in C, and the file stays a plain loop over rows.
The library is built as an (empty) extension module so the import system finds it wherever the
package is installed; it is compiled -O3 without -march=native, so a built wheel is portable.
"""

from __future__ import annotations

import ctypes
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cache

import numpy as np

from . import compiled_library
from .gear_model import THETA, THETA_DOT
from .roll_moment_grid import RollMomentGrid

ENVIRONMENT = "NLG_FREE_PLAY_KERNEL"
KERNELS = compiled_library.KERNELS
TABLES = ("eigenvalues", "to_state", "to_modal", "input_modal", "force_modal", "acceleration_weights", "input_row",
          "force_row", "decay", "input_response", "force_response", "projected_decay", "projected_input",
          "projected_force")
_REAL = ("input_row", "force_row", "projected_input", "projected_force")
DERIVED_TABLES = ("scan_decay", "scan_input", "scan_force", "segment_terms", "edge_carry")  # built here from TABLES


class _RunSettings(ctypes.Structure):
    _fields_ = [("steps", ctypes.c_int64), ("chunk", ctypes.c_int64), ("counted_from", ctypes.c_int64),
                ("threshold", ctypes.c_double), ("bounded", ctypes.c_int64 * 5), ("bounds", ctypes.c_double * 5)]


class _RollGrid(ctypes.Structure):
    _fields_ = ([("count", ctypes.c_int64)] + [(name, ctypes.c_double) for name in ("spacing", "speed", "step", "ramp_in")]
                + [(name, ctypes.c_void_p) for name in ("moment", "slope", "curvature")])


class _Tables(ctypes.Structure):
    _fields_ = ([(name, ctypes.c_int64) for name in ("speeds", "width", "substeps", "theta", "theta_dot")]
                + [(name, ctypes.c_double) for name in ("step", "gap", "moment")]
                + [(name, ctypes.c_void_p) for name in TABLES + DERIVED_TABLES])


@cache
def library() -> ctypes.CDLL | None:
    """The built kernel, or None if the extension was not compiled."""
    lib = compiled_library.load("_free_play_kernel")
    if lib is None:
        return None
    pointer = ctypes.c_void_p
    lib.free_play_may_leave.argtypes = [pointer, ctypes.c_int64] + [pointer] * 4
    lib.free_play_may_leave.restype = None
    lib.free_play_resolve.argtypes = [pointer, ctypes.c_int64] + [pointer] * 5
    lib.free_play_resolve.restype = ctypes.c_int64
    lib.free_play_advance.argtypes = ([pointer, ctypes.c_int64, ctypes.c_int64] + [pointer] * 6 + [ctypes.c_int64]
                                      + [pointer] * 5)
    lib.free_play_advance.restype = ctypes.c_int64
    lib.free_play_run.argtypes = [pointer, pointer, pointer, ctypes.c_int64, pointer, ctypes.c_int64] + [pointer] * 3
    lib.free_play_run.restype = ctypes.c_int64
    return lib


def chosen(kernel: str | None = None) -> str:
    """The kernel to use: `kernel`, else $NLG_FREE_PLAY_KERNEL, else "compiled" if built."""
    return compiled_library.choose(kernel, ENVIRONMENT, library() is not None, "free-play")


def _address(array: np.ndarray) -> int:
    return array.ctypes.data


class CompiledKernel:
    """The C loops on one FreePlayStepper's tables (named as its fields: TABLES; contiguous copies
    kept alive here), its speed_index, step h [s], gap theta_fp [rad] and moment K_theta theta_fp [N m]."""

    def __init__(self, tables: Mapping[str, np.ndarray], speed_index: np.ndarray, step: float, gap: float,
                 moment: float) -> None:
        self.lib = library()
        speeds, _, points, self.width = tables["decay"].shape
        self.speed_index = np.ascontiguousarray(speed_index, dtype=np.int64)
        self.arrays = {name: np.ascontiguousarray(tables[name], dtype=float if name in _REAL else complex)
                       for name in TABLES}
        if self.width > 16 or points > 1025:
            raise ValueError(f"free-play kernel: {self.width} modes per region (at most 16), {points - 1} "
                             "sub-steps (at most 1024)")
        self.arrays.update(_derived_tables(self.arrays, step))
        self.tables = _Tables(speeds, self.width, points - 1, THETA, THETA_DOT, step, gap, moment,
                              *(_address(self.arrays[name]) for name in TABLES + DERIVED_TABLES))
        self.handle = ctypes.addressof(self.tables)

    def may_leave(self, region: np.ndarray, start: np.ndarray, end: np.ndarray) -> np.ndarray:
        region = np.ascontiguousarray(region, dtype=np.int64)
        start, end = (np.ascontiguousarray(x, dtype=float) for x in (start, end))
        out = np.empty(region.size, dtype=np.uint8)
        self.lib.free_play_may_leave(self.handle, region.size, *map(_address, (region, start, end, out)))
        return out.view(bool)

    def resolve(self, rows: np.ndarray, region: np.ndarray, eta: np.ndarray, a: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        speed = np.ascontiguousarray(self.speed_index[rows])
        region_out = np.array(region, dtype=np.int64)
        eta_out = np.array(eta, dtype=complex, order="C")
        a = np.ascontiguousarray(a, dtype=float)
        peak = np.empty(speed.size)
        failed = self.lib.free_play_resolve(self.handle, speed.size,
                                            *map(_address, (speed, region_out, eta_out, a, peak)))
        _check(failed)
        return eta_out, region_out.astype(np.asarray(region).dtype, copy=False), peak

    def advance(self, eta: np.ndarray, region: np.ndarray, previous: np.ndarray, coefficients: np.ndarray,
                u: np.ndarray, counted_from: int, peaks: np.ndarray, out: tuple[np.ndarray, ...] | None = None
                ) -> tuple[np.ndarray, ...]:
        count, steps = eta.shape[0], coefficients.shape[2]
        eta = np.array(eta, dtype=complex, order="C")
        region_out = np.array(region, dtype=np.int64)
        previous, peaks = (np.array(x, dtype=float, order="C") for x in (previous, peaks))
        coefficients, u = (np.ascontiguousarray(x, dtype=float) for x in (coefficients, u))
        history, regions, event, acceleration = per_sample_outputs(count, self.width, steps, out)
        speed = self.speed_index[:count]
        failed = self.lib.free_play_advance(
            self.handle, count, steps, *map(_address, (speed, eta, region_out, previous, coefficients, u)),
            counted_from, *map(_address, (peaks, history, regions, event, acceleration)))
        _check(failed)
        return (eta, region_out.astype(np.asarray(region).dtype, copy=False), previous, peaks, history, regions, event,
                acceleration)


    def run(self, row: int, eta: np.ndarray, region: int, previous: np.ndarray, grid: RollMomentGrid | None,
            speed: float, ramp_in: float, settings: RunSettings) -> tuple[float, bool]:
        """(peak |y''| [m/s^2], diverged) of batch row `row` run from modal state eta (W,) in `region` with
        (theta, theta') previous, driven by `grid` at `speed` [m/s] faded in over ramp_in [s] (None: no
        runway): sweeps.free_play_peak_sweep's loop for one row in one C pass (free_play_kernel.c free_play_run)."""
        eta = np.ascontiguousarray(eta, dtype=complex)
        previous = np.ascontiguousarray(previous, dtype=float)
        if grid is None:
            roll = _RollGrid(0, 1.0, speed, self.tables.step, ramp_in, None, None, None)
        else:
            arrays = tuple(np.ascontiguousarray(getattr(grid, name), dtype=float)
                           for name in ("moment", "moment_slope", "moment_curvature"))
            roll = _RollGrid(arrays[0].size, grid.spacing, speed, self.tables.step, ramp_in, *map(_address, arrays))
        peak, diverged = ctypes.c_double(), ctypes.c_uint8()
        failed = self.lib.free_play_run(self.handle, ctypes.byref(settings.struct), ctypes.byref(roll),
                                        int(self.speed_index[row]), _address(eta), int(region), _address(previous),
                                        ctypes.byref(peak), ctypes.byref(diverged))
        if failed < 0:
            raise MemoryError("free-play kernel: no memory for a run's crest intervals")
        _check(failed)
        return peak.value, bool(diverged.value)


@dataclass(frozen=True)
class RunSettings:
    """How every run of a sweep goes (free_play_kernel.c run_settings): `steps` steps, the reference's
    chunks of `chunk` steps (its escape checks and crest windows), peaks from sample counted_from on,
    crests refined above `threshold` of the peak, escape when |z[i]| > bound for (i, bound) in `bounds`."""

    steps: int
    chunk: int
    counted_from: int
    threshold: float
    bounds: tuple[tuple[int, float], ...]

    @property
    def struct(self) -> _RunSettings:
        indices, limits = zip(*self.bounds)
        return _RunSettings(self.steps, self.chunk, self.counted_from, self.threshold, (ctypes.c_int64 * 5)(*indices),
                            (ctypes.c_double * 5)(*limits))


def per_sample_outputs(count: int, width: int, steps: int, out: tuple[np.ndarray, ...] | None = None
                       ) -> tuple[np.ndarray, ...]:
    """history (B, W, K+1) complex, regions (B, K+1) int8, event (B, K) bool, acceleration (B, K+1)
    of an advance: the last four arrays of `out` (a previous advance's result) when their shapes fit, so
    a sweep's chunks reuse their memory (fresh pages of a 36-MB history cost a third of the kernel's time)."""
    shapes = ((count, width, steps + 1), (count, steps + 1), (count, steps), (count, steps + 1))
    types = (complex, np.int8, bool, float)
    if out is not None and all(a.shape == s and a.dtype == t and a.flags.c_contiguous
                               for a, s, t in zip(out[-4:], shapes, types)):
        return tuple(out[-4:])
    return tuple(np.empty(s, dtype=t) for s, t in zip(shapes, types))


def _derived_tables(tables: Mapping[str, np.ndarray], step: float) -> dict[str, np.ndarray]:
    """The projected tables with the sub-point axis last (free_play_kernel.c, Tables.scan_*), and per mode the
    magnitudes the bounds of y'' and theta on a segment use (Tables.segment_terms, free_play_kernel.c
    segment_cubic): |w|, |theta row of to_state|, |lambda|, |b|, |f| and max(1, e^{Re lambda h})."""
    lam = tables["eigenvalues"]
    segment_terms = np.stack([np.abs(tables["acceleration_weights"]), np.abs(tables["to_state"][:, :, THETA]),
                              np.abs(lam), np.abs(tables["input_modal"]), np.abs(tables["force_modal"]),
                              np.maximum(1.0, np.exp(lam.real * step))], axis=-1)
    # the carry across an edge from kind k (free_play_kernel.c Tables.edge_carry): the new kind's to_modal without
    # theta's column times the old kind's to_state without theta's row (theta is set to the edge apart)
    to_modal = tables["to_modal"][:, ::-1].copy()  # (S, 2, W, 8): the new kind's, indexed by the old kind
    to_modal[..., THETA] = 0.0
    to_state = tables["to_state"]
    edge_carry = np.concatenate([to_modal @ to_state.real, -(to_modal @ to_state.imag)], axis=-1)
    decay = np.moveaxis(tables["projected_decay"], 2, -1)  # (S, 2, 2, W, I+1)
    parts = np.stack([decay.real, -decay.imag], axis=4)  # Re(d eta) = Re d Re eta - Im d Im eta
    shape = decay.shape[:3] + (2 * decay.shape[3], decay.shape[4])
    return {"scan_decay": np.ascontiguousarray(parts.reshape(shape)),
            "scan_input": np.ascontiguousarray(np.moveaxis(tables["projected_input"], 2, -1)),
            "scan_force": np.ascontiguousarray(np.moveaxis(tables["projected_force"], 2, -1)),
            "segment_terms": np.ascontiguousarray(segment_terms), "edge_carry": np.ascontiguousarray(edge_carry)}


def _check(failed: int) -> None:
    if failed:
        raise RuntimeError("free play: more than 16 region changes within one step; use a smaller step")
