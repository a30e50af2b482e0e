"""Fixtures of the integration tests (real node processes over DDS on loopback)."""
import pytest
from node_procs import Probe


@pytest.fixture
def probe():
    """A test-side node recording /gear/state and the gear node's /diagnostics."""
    with Probe() as p:
        yield p
