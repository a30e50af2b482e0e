"""One row of the reproduction report (docs/reproduction.md): a claim of the paper and its verdict here."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Claim:
    claim: str
    paper: str
    model: str
    verdict: str
    reason: str
