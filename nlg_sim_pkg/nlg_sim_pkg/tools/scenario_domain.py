"""A ROS_DOMAIN_ID of its own for each nlg-scenario run (docs/scenarios.md, "DDS"); no ROS.

One in 1..101 that is not the caller's own (a test session's other nodes use that), not held by
another nlg-scenario run (a lock file per domain in ``$TMPDIR/nlg-scenario-domains/``, held until
the returned file is closed), and whose RTPS discovery port of participant 0 is free. A scenario
with ``controller: external`` runs in the caller's domain, where that controller is, held by the
same lock.
"""

from __future__ import annotations

import fcntl
import os
import socket
import tempfile
from pathlib import Path
from typing import IO

DOMAIN_RANGE = range(1, 102)  # ROS_DOMAIN_ID 1..101: the ports of higher ones collide with Linux's ephemeral range


def _port_free(domain: int) -> bool:
    """Nobody holds the unicast discovery port of participant 0 of this domain (RTPS port mapping:
    7400 + 250 d + 10): a best-effort sign that no DDS participant lives there."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.bind(("127.0.0.1", 7410 + 250 * domain))
        except OSError:
            return False
    return True


def _lock(domain: int) -> IO[str] | None:
    lock_dir = Path(tempfile.gettempdir()) / "nlg-scenario-domains"
    lock_dir.mkdir(exist_ok=True)
    handle = open(lock_dir / f"{domain}.lock", "w")
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        handle.close()
        return None
    return handle


def claim_external_domain() -> tuple[int, IO[str]]:
    """The caller's ROS_DOMAIN_ID, for a scenario whose controller is ``external``: it runs there
    already. Held like the others, so that no other nlg-scenario run starts a graph beside it."""
    domain = int(os.environ["ROS_DOMAIN_ID"])
    handle = _lock(domain)
    if handle is None:
        raise RuntimeError(f"ROS_DOMAIN_ID {domain} (of the external controller) is held by another nlg-scenario run")
    return domain, handle


def claim_domain() -> tuple[int, IO[str]]:
    """A ROS_DOMAIN_ID for one run (module docstring). Starts from one derived from the pid, so
    that parallel runners spread."""
    inherited = os.environ.get("ROS_DOMAIN_ID", "")
    start = os.getpid() % len(DOMAIN_RANGE)
    for i in range(len(DOMAIN_RANGE)):
        domain = DOMAIN_RANGE[(start + i) % len(DOMAIN_RANGE)]
        if str(domain) == inherited:
            continue
        handle = _lock(domain)
        if handle is None:
            continue
        if _port_free(domain):
            return domain, handle
        handle.close()
    raise RuntimeError("no free ROS_DOMAIN_ID in 1..101 (every one locked by another nlg-scenario run or in use)")
