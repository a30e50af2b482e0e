"""Node parameters declared from one table of specs: description, unit, range, choices, mutability.

Each node lists its parameters as :class:`Spec` rows. :func:`declare` declares them with a
``ParameterDescriptor`` (description with the unit, ``floating_point_range`` /
``integer_range``, ``read_only`` for what only takes effect at start) and installs an
on-set-parameters callback that refuses a bad change with the reason (name, unit, range).
A bad value at start (from ``-p`` or ``--params-file``) raises :class:`StartupError` naming the
parameter, its unit and its range, which :func:`nlg_sim_pkg.nodes.entry_point.run` turns into a
one-line error and a non-zero exit. :func:`check` is pure (no ROS) and testable on its own.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Sequence

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.parameter import Parameter

from .. import config_files
from ..core import parameters


class StartupError(RuntimeError):
    """A node cannot start with its parameters or files; the message says why, in one line."""


@dataclass(frozen=True)
class Spec:
    """One parameter: default (its Python type fixes the ROS type), meaning, unit and range."""

    name: str
    default: Any
    description: str
    unit: str = "-"
    low: float | None = None  # inclusive bounds for numbers
    high: float | None = None
    choices: tuple[str, ...] | None = None  # allowed values of a string parameter
    read_only: bool = True  # True: only read at start (restart the node to change it)

    def range_text(self) -> str:
        if self.choices is not None:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        if self.low is not None and self.high is not None:
            return f"[{self.low:g}, {self.high:g}] {self.unit}"
        return "any " + type(self.default).__name__

    def describe(self) -> str:
        text = f"{self.description} [{self.unit}], {self.range_text()}"
        return text + ("" if self.read_only else "; can be changed while running")

    def descriptor(self) -> ParameterDescriptor:
        d = ParameterDescriptor(description=self.describe(), read_only=self.read_only)
        if isinstance(self.default, bool):
            return d
        if isinstance(self.default, float) and self.low is not None and self.high is not None:
            d.floating_point_range = [FloatingPointRange(from_value=float(self.low),
                                                         to_value=float(self.high), step=0.0)]
        elif isinstance(self.default, int) and self.low is not None and self.high is not None:
            d.integer_range = [IntegerRange(from_value=int(self.low), to_value=int(self.high), step=1)]
        return d


def check(spec: Spec, value: Any) -> str | None:
    """None when value is acceptable for spec, else the reason (names parameter, unit, range)."""
    expected = type(spec.default)
    if expected is float and isinstance(value, int) and not isinstance(value, bool):
        return f"{spec.name} must be a floating-point number in {spec.unit} (write {value}.0), got {value!r}"
    if not isinstance(value, expected) or (expected is int and isinstance(value, bool)):
        return f"{spec.name} must be of type {expected.__name__}, got {value!r}"
    if spec.choices is not None and value not in spec.choices:
        return f"{spec.name} = {value!r} is not {spec.range_text()} ({spec.description})"
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        if isinstance(value, float) and not math.isfinite(value):
            return f"{spec.name} [{spec.unit}] must be finite, got {value!r}"
        if (spec.low is not None and value < spec.low) or (spec.high is not None and value > spec.high):
            return f"{spec.name} = {value!r} {spec.unit} is outside {spec.range_text()} ({spec.description})"
    return None


def declare(node: Node, specs: Sequence[Spec],
            extra_check: Callable[[dict[str, Any]], str | None] | None = None) -> dict[str, Any]:
    """Declare specs on node, validate the start values and guard later changes.

    extra_check(values) may refuse a combination (e.g. a ramp rate whose sign does not match
    end - start). Returns {name: value} as started.
    """
    by_name = {s.name: s for s in specs}
    values: dict[str, Any] = {}

    def on_set(params: list[Parameter]) -> SetParametersResult:
        proposed = dict(values)
        for p in params:
            spec = by_name.get(p.name)
            if spec is None:
                continue  # e.g. use_sim_time: rclpy's own
            if p.name in values and spec.read_only:
                return SetParametersResult(successful=False, reason=(
                    f"{p.name} is fixed at start ({spec.description}); restart the node to change it"))
            reason = check(spec, p.value)
            if reason is not None:
                return SetParametersResult(successful=False, reason=reason)
            proposed[p.name] = p.value
        if extra_check is not None and len(proposed) == len(by_name):
            reason = extra_check(proposed)
            if reason is not None:
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)
    for spec in specs:
        try:
            value = node.declare_parameter(spec.name, spec.default, spec.descriptor()).value
        except ParameterException as exc:  # range (descriptor) or on_set refusal
            raise StartupError(f"parameter {spec.name} [{spec.unit}] must be {spec.range_text()}: {exc}") from None
        values[spec.name] = value
    if extra_check is not None:
        reason = extra_check(values)
        if reason is not None:
            raise StartupError(f"parameters refused: {reason}")

    def post_set(params: list[Parameter]) -> None:
        for p in params:
            if p.name in by_name:
                values[p.name] = p.value

    node.add_post_set_parameters_callback(post_set)
    return values


def help_text(node_name: str, summary: str, specs: Sequence[Spec]) -> str:
    """--help of a node executable: what it does and its parameters (no ROS needed)."""
    lines = [f"usage: {node_name} [--ros-args -p NAME:=VALUE | --params-file FILE ...]", "", summary, "",
             "parameters:"]
    for s in specs:
        lines.append(f"  {s.name} (default {s.default!r}): {s.describe()}")
    return "\n".join(lines)


def load_parameter_set(path: str) -> parameters.ParameterSet:
    """The gear/runway parameter file (empty: the shipped baseline.yaml), or StartupError why not."""
    file = path or str(config_files.config_file("baseline.yaml"))
    try:
        return parameters.load(file)
    except (OSError, ValueError) as exc:
        raise StartupError(f"config_file {file!r}: {exc}") from None
