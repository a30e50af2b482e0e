"""Where the shipped YAML parameter files are found (source tree, venv, or a colcon install).

Order: ``$NLG_SIM_CONFIG_DIR``; the repository's top-level ``config/`` when running from a
source checkout (editable install); ``<prefix>/share/nlg_sim_pkg/config`` as installed by
setup.py's data_files (a venv or a colcon install space, found from this file's location and
from ``sys.prefix``).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

PACKAGE = "nlg_sim_pkg"


def config_dir() -> Path:
    """The directory holding baseline.yaml and the other shipped parameter files."""
    override = os.environ.get("NLG_SIM_CONFIG_DIR")
    if override:
        return Path(override)
    here = Path(__file__).resolve()
    candidates = [here.parents[2] / "config"]  # <repo>/nlg_sim_pkg/nlg_sim_pkg/config_files.py
    # <prefix>/lib/pythonX.Y/site-packages/nlg_sim_pkg/config_files.py -> <prefix>/share/...
    candidates.append(here.parents[4] / "share" / PACKAGE / "config")
    candidates.append(Path(sys.prefix) / "share" / PACKAGE / "config")
    for candidate in candidates:
        if (candidate / "baseline.yaml").is_file():
            return candidate
    searched = ", ".join(str(c) for c in candidates)
    raise FileNotFoundError(f"no {PACKAGE} config directory with baseline.yaml (searched {searched}); "
                            "set NLG_SIM_CONFIG_DIR")


def config_file(name: str) -> Path:
    """A shipped parameter file by name, e.g. ``config_file("baseline.yaml")``."""
    return config_dir() / name
