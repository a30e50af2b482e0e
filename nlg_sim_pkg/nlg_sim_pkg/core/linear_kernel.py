"""The compiled linear sweep (linear_kernel.c), loaded with ctypes: all runs of one speed in one C pass.

sweeps.linear_peak_sweep keeps its numpy path as the reference (the runway's Hermite read-back and
fade-in as arrays, lti.ModalStepper.response's real IIR filters, sweeps._exact_peaks); with the
kernel built it runs, per speed, one C loop over the samples of every runway that does the same:
input read-back and fade, the exact modal recursion, the peak with its exact refinement inside the
steps beside the candidate crests, and the unloaded count of Eq. 4. Nothing is held per sample but
the candidate crests, so a speed costs a pass over its samples and no array traffic (issue 16:
the linear sweep through the CLI against a plain C loop of the ZOH update).
NLG_LINEAR_KERNEL selects: "numpy" the reference, "compiled" the kernel (an error if not built),
unset: the kernel if built, else numpy. Why a C extension (not numba) is said in free_play_kernel.py;
the same reasons hold here.
"""

from __future__ import annotations

import ctypes
from collections.abc import Sequence
from functools import cache

import numpy as np

from . import compiled_library
from .lti import HERMITE_FROM_SAMPLES, ModalStepper
from .roll_moment_grid import RollMomentGrid

ENVIRONMENT = "NLG_LINEAR_KERNEL"
KERNELS = compiled_library.KERNELS
WIDTH = 6  # linear_kernel.c's fixed vector width of modes


class _System(ctypes.Structure):
    _fields_ = ([(name, ctypes.c_int64) for name in ("count", "modes", "points")]
                + [(name, ctypes.c_double) for name in ("spacing", "speed", "step", "ramp_in", "feedthrough",
                                                        "threshold", "unloaded")]
                + [(name, ctypes.c_void_p) for name in ("pole_re", "pole_im", "gain_re", "gain_im", "weight_re",
                                                        "weight_im", "decay_re", "decay_im", "dense_input")])


@cache
def library() -> ctypes.CDLL | None:
    """The built kernel, or None if the extension was not compiled."""
    lib = compiled_library.load("_linear_kernel")
    if lib is None:
        return None
    pointer = ctypes.c_void_p
    lib.linear_sweep_speed.argtypes = [pointer, ctypes.c_int64, ctypes.c_int64, ctypes.c_int64] + [pointer] * 6
    lib.linear_sweep_speed.restype = ctypes.c_int64
    return lib


def chosen(kernel: str | None = None) -> str:
    """The kernel to use: `kernel`, else $NLG_LINEAR_KERNEL, else "compiled" if built."""
    return compiled_library.choose(kernel, ENVIRONMENT, library() is not None, "linear")


class SpeedKernel:
    """The C pass on a ModalStepper's speeds for R roll-moment grids: those of one spacing and size (e.g. the
    classes of one sweep) stacked (n, count) and run in one call, each other grid in its own (realisations
    of an ensemble differ in their highest frequency, so in spacing)."""

    def __init__(self, stepper: ModalStepper, tables: Sequence[RollMomentGrid]) -> None:
        self.lib = library()
        self.stepper = stepper
        self.runs = len(tables)
        self.groups: list[tuple[np.ndarray, float, tuple[np.ndarray, ...]]] = []  # (rows, spacing, grids)
        left = list(range(self.runs))
        while left:
            same = [r for r in left if tables[left[0]].same_grid(tables[r])]
            left = [r for r in left if r not in same]
            grids = tuple(np.ascontiguousarray(np.stack([getattr(tables[r], field) for r in same]), dtype=float)
                          for field in ("moment", "moment_slope", "moment_curvature", "mean_curvature"))
            self.groups.append((np.array(same), tables[same[0]].spacing, grids))
        gains = stepper.input_gains @ HERMITE_FROM_SAMPLES  # (S, M, 4) on (u_k, u_{k+1}, h u'_k, h u'_{k+1})
        # modes padded with zero tables (pole 0, no input, no weight: they stay at 0) to at least WIDTH, the
        # fixed width the C loop is vectorised for; gains mode-last (S, 4, W)
        modes = stepper.poles.shape[1]
        self.width = max(modes, WIDTH)
        pad = ((0, 0), (0, self.width - modes))
        parts = {"pole": np.pad(stepper.poles, pad), "gain": np.pad(np.swapaxes(gains, 1, 2), ((0, 0),) + pad),
                 "weight": np.pad(stepper.output_weights, pad), "decay": np.pad(stepper.dense_decay, ((0, 0),) + pad)}
        self.arrays = {f"{name}_{side}": np.ascontiguousarray(getattr(value, side), dtype=float)
                       for name, value in parts.items() for side in ("real", "imag")}
        self.arrays["dense_input"] = np.ascontiguousarray(stepper.dense_input, dtype=float)

    def run(self, index: int, speed: float, steps: int, first: int, ramp_in: float, threshold: float,
            unloaded: float) -> tuple[np.ndarray, np.ndarray]:
        """(peaks (R,), unloaded counts (R,)) of speed `index` (`speed` [m/s]) over `steps` steps, peaks counted
        from sample `first`; `unloaded`: the mean-curvature bar of Eq. 4 [1/m] (+inf: never, -inf: always)."""
        st = self.stepper
        a = self.arrays
        tables = [a[name][index].ctypes.data for name in ("pole_real", "pole_imag", "gain_real", "gain_imag",
                                                          "weight_real", "weight_imag", "decay_real", "decay_imag",
                                                          "dense_input")]
        peaks = np.empty(self.runs)
        counts = np.empty(self.runs, dtype=np.int64)
        for rows, spacing, grids in self.groups:
            system = _System(grids[0].shape[1], self.width, st.dense_decay.shape[1], spacing, speed, st.step, ramp_in,
                             float(st.feedthrough[index]), threshold, unloaded, *tables)
            group_peaks, group_counts = np.empty(rows.size), np.empty(rows.size, dtype=np.int64)
            failed = self.lib.linear_sweep_speed(ctypes.byref(system), rows.size, steps, first,
                                                 *(g.ctypes.data for g in grids), group_peaks.ctypes.data,
                                                 group_counts.ctypes.data)
            if failed:
                raise RuntimeError(f"linear kernel: {self.width} modes, {st.dense_decay.shape[1]} sub-points or the "
                                   "settling index out of its range, or out of memory")
            peaks[rows], counts[rows] = group_peaks, group_counts
        return peaks, counts
