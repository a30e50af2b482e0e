"""The C kernels of the core, built by setup.py as (otherwise empty) extension modules and loaded with ctypes.

An extension module is found by the import system wherever the package is installed (pip, editable,
colcon's install space); its file is then opened as a plain shared library. None when it was not
built (no compiler at install time): each caller then runs its numpy reference.
"""

from __future__ import annotations

import ctypes
import importlib
import os


def load(module: str, package: str = "nlg_sim_pkg.core") -> ctypes.CDLL | None:
    """The shared library of <package>.<module>, or None if it was not built."""
    try:
        found = importlib.import_module(f"{package}.{module}")
    except ImportError:
        return None
    return ctypes.CDLL(found.__file__)


KERNELS = ("numpy", "compiled")  # the numpy reference, the C kernel


def choose(kernel: str | None, environment: str, built: bool, what: str) -> str:
    """The kernel to use: `kernel`, else $environment, else "compiled" if built (what: the kernel's name for
    the error, e.g. "linear")."""
    name = kernel or os.environ.get(environment, "").strip() or ("compiled" if built else "numpy")
    if name not in KERNELS:
        raise ValueError(f"{environment} = {name!r}: expected one of {', '.join(KERNELS)}")
    if name == "compiled" and not built:
        raise RuntimeError(f"the compiled {what} kernel is not built (run 'make setup'); "
                           f"{environment}=numpy runs the numpy reference")
    return name
