"""argparse value types of nlg-analyze: each refuses a bad value with one line naming the rule."""

from __future__ import annotations

import argparse
import math

import numpy as np


def finite(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def positive(text: str) -> float:
    value = finite(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text!r}")
    return value


def non_negative(text: str) -> float:
    value = finite(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a finite number >= 0, got {text!r}")
    return value


def fraction(text: str) -> float:
    value = finite(text)
    if not 0.0 <= value < 1.0:
        raise argparse.ArgumentTypeError(f"expected a fraction in [0, 1), got {text!r}")
    return value


def seed(text: str) -> int:
    if not text.isdigit():
        raise argparse.ArgumentTypeError(f"seed must be an integer >= 0, got {text!r}")
    return int(text)


def speed_list(text: str) -> list[float]:
    """Comma-separated speeds in km/h, each finite and >= 0."""
    try:
        values = [float(part) for part in text.split(",") if part.strip() != ""]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated speeds in km/h, got {text!r}") from None
    if not values or any(not math.isfinite(v) or v < 0 for v in values):
        raise argparse.ArgumentTypeError(f"speeds must be finite and >= 0 km/h, got {text!r}")
    return values


def speeds(text: str) -> list[float]:
    """Speeds in km/h: a comma list (50,100,200) or an even grid A:B:N (N speeds from A to B, ends included)."""
    if ":" not in text:
        return speed_list(text)
    parts = text.split(":")
    if len(parts) != 3:
        raise argparse.ArgumentTypeError(f"speeds are a comma list or A:B:N (km/h, km/h, count), got {text!r}")
    low, high = non_negative(parts[0]), non_negative(parts[1])
    if not parts[2].isdigit() or int(parts[2]) < 1 or high < low or (int(parts[2]) == 1 and high != low):
        raise argparse.ArgumentTypeError(f"speed grid A:B:N needs 0 <= A <= B km/h and a whole N >= 1 "
                                         f"(N = 1 only with A = B), got {text!r}")
    return [float(v) for v in np.linspace(low, high, int(parts[2]))]  # as sweep's --speeds-kmh-range


def count(text: str) -> int:
    """A whole number >= 1 (realisations, workers, shard sizes)."""
    if not text.isdigit() or int(text) < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {text!r}")
    return int(text)


def ramp_spec(text: str) -> list[float]:
    """START_KMH,END_KMH,RATE_MPS2[,HOLD_S]: finite numbers (whether they make a ramp is SpeedRamp's rule)."""
    parts = text.split(",")
    if len(parts) not in (3, 4):
        raise argparse.ArgumentTypeError(f"ramp is START_KMH,END_KMH,RATE_MPS2[,HOLD_S], got {text!r}")
    return [finite(p) for p in parts]


def range_spec(text: str) -> list[float]:
    """LOW_KMH,HIGH_KMH,COUNT."""
    parts = text.split(",")
    if len(parts) != 3:
        raise argparse.ArgumentTypeError(f"speed range is LOW_KMH,HIGH_KMH,COUNT, got {text!r}")
    low, high, count = (non_negative(p) for p in parts)
    if not (high >= low and count >= 1 and count == int(count)):
        raise argparse.ArgumentTypeError(f"speed range needs HIGH >= LOW and a whole COUNT >= 1, got {text!r}")
    return [low, high, count]


def _span(text: str, what: str) -> list[float]:
    parts = text.split(":")
    if len(parts) != 2:
        raise argparse.ArgumentTypeError(f"{what} is LOW:HIGH, got {text!r}")
    low, high = (finite(p) for p in parts)
    if not low < high:
        raise argparse.ArgumentTypeError(f"{what} needs LOW < HIGH, got {text!r}")
    return [low, high]


def speed_span(text: str) -> list[float]:
    """LOW_KMH:HIGH_KMH with 0 < LOW < HIGH."""
    low, high = _span(text, "speed range")
    if not low > 0:
        raise argparse.ArgumentTypeError(f"speed range needs 0 < LOW < HIGH km/h, got {text!r}")
    return [low, high]


def speed_window(text: str) -> list[float]:
    """LOW_KMH:HIGH_KMH with 0 <= LOW < HIGH."""
    low, high = _span(text, "speed range")
    if low < 0:
        raise argparse.ArgumentTypeError(f"speed range needs 0 <= LOW < HIGH km/h, got {text!r}")
    return [low, high]


def value_span(text: str) -> list[float]:
    """LOW:HIGH of a parameter, finite, LOW < HIGH (its own range is the parameter's rule)."""
    return _span(text, "range")


def whole(text: str) -> int:
    """A whole number >= 2 (points of a branch or a curve)."""
    if not text.isdigit() or int(text) < 2:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 2, got {text!r}")
    return int(text)
