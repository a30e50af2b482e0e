"""The one error of the bag code, writing (:mod:`.bag_writer`) and reading (:mod:`nlg_sim_pkg.replay.bag`)."""

from __future__ import annotations


class BagError(RuntimeError):
    """A bag cannot be created, written or read; the message says which file and why, in one line."""
