"""The C kernels of the core, built by setup.py as (otherwise empty) extension modules and loaded with ctypes.

An extension module is found by the import system wherever the package is installed (pip, editable,
colcon's install space); its file is then opened as a plain shared library. None when it was not
built (no compiler at install time): each caller then runs its numpy reference.
"""

from __future__ import annotations

import ctypes
import importlib


def load(module: str) -> ctypes.CDLL | None:
    """The shared library of nlg_sim_pkg.core.<module>, or None if it was not built."""
    try:
        found = importlib.import_module(f"nlg_sim_pkg.core.{module}")
    except ImportError:
        return None
    return ctypes.CDLL(found.__file__)
