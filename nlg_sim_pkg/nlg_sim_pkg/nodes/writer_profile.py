"""The Fast DDS writer settings every node of ours starts with, unless the user configures Fast DDS.

A reliable Fast DDS 2.x writer restarts a "NACK suppression" timer for each matched reader at each
sample it sends; with the default suppression of 0 s that timer has always expired by the next
sample, so every sample costs one wake-up of the participant's event thread per reader (the
condition-variable signal in ``ReaderProxy::from_unsent_to_status``). At a state every 1-ms step
to two readers that was about four wake-ups of the gear's event thread a step, and one or two in
the runway and the damper, on a 2-core machine that runs the whole loop (bench/README.md,
2026-12-18, "lockstep speed"). A suppression of SUPPRESSION_S keeps the timer armed between samples:
one wake-up per SUPPRESSION_S. What it changes: a NACK that arrives within SUPPRESSION_S of a
sample's sending is ignored (the sample is taken to be on its way); the reader asks again at the
writer's next heartbeat, so a lost sample is repaired at most that much later. Delivery stays
reliable, and nothing else of the QoS changes (rmw_fastrtps sets the ROS QoS over this profile).

How: Fast DDS reads a default profile from the XML file named by FASTRTPS_DEFAULT_PROFILES_FILE
when a participant is created. Where the user has set that variable (or FASTDDS_DEFAULT_PROFILES_FILE,
or RMW_FASTRTPS_USE_QOS_FROM_XML), or the working directory has a DEFAULT_FASTRTPS_PROFILES.xml
(which Fast DDS loads as well), the user's configuration is left alone. Otherwise the profile is
written once to a file of this user's (named by its content) and the variable set for this process,
before rclpy.init. Only a node process does this (entry_point.run): importing the package does not.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path

SUPPRESSION_S = 0.005  # > the 1-ms step and the 0.5-ms lockstep step; Fast DDS's own NACK response delay
PROFILES_VARIABLE = "FASTRTPS_DEFAULT_PROFILES_FILE"
USER_SETTINGS = (PROFILES_VARIABLE, "FASTDDS_DEFAULT_PROFILES_FILE", "RMW_FASTRTPS_USE_QOS_FROM_XML")
CWD_PROFILES = "DEFAULT_FASTRTPS_PROFILES.xml"

PROFILE_XML = f"""<?xml version="1.0" encoding="UTF-8"?>
<!-- written by nlg_sim_pkg.nodes.writer_profile (why: its docstring); set {PROFILES_VARIABLE} to use your own -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <data_writer profile_name="nlg_sim_writer" is_default_profile="true">
      <times>
        <nackSupressionDuration><sec>0</sec><nanosec>{round(SUPPRESSION_S * 1e9)}</nanosec></nackSupressionDuration>
      </times>
    </data_writer>
  </profiles>
</dds>
"""


def user_configures_fast_dds(environ: os._Environ[str] | dict[str, str], cwd: Path) -> bool:
    return any(environ.get(name) for name in USER_SETTINGS) or (cwd / CWD_PROFILES).exists()


def profile_path(directory: Path) -> Path:
    digest = hashlib.sha256(PROFILE_XML.encode()).hexdigest()[:12]
    return directory / f"nlg_sim_fastdds_writer_{digest}.xml"


def use_writer_profile(environ: os._Environ[str] | dict[str, str] = os.environ, cwd: Path | None = None,
                       directory: Path | None = None) -> Path | None:
    """Point PROFILES_VARIABLE at the profile (written if missing) unless the user configures Fast DDS;
    the file, or None (left to the user, or no file could be written: Fast DDS's defaults then)."""
    if user_configures_fast_dds(environ, cwd or Path.cwd()):
        return None
    directory = directory or Path(tempfile.gettempdir()) / f"nlg_sim-{os.getuid()}"
    path = profile_path(directory)
    try:
        directory.mkdir(mode=0o700, exist_ok=True)
        if directory.is_symlink() or directory.stat().st_uid != os.getuid():
            return None  # not ours: write nothing there
        if not path.is_file() or path.read_text() != PROFILE_XML:
            with tempfile.NamedTemporaryFile("w", dir=directory, delete=False, suffix=".tmp") as out:
                out.write(PROFILE_XML)
            os.replace(out.name, path)  # whole or not at all, also with nodes starting side by side
    except OSError:
        return None
    environ[PROFILES_VARIABLE] = str(path)
    return path
