"""Node parameters declared from one table of specs: description, unit, range, choices, mutability.

Each node lists its parameters as :class:`Spec` rows. :func:`declare` declares them with a
``ParameterDescriptor`` (description with the unit, ``floating_point_range`` /
``integer_range``, ``read_only`` for what only takes effect at start) and installs an
on-set-parameters callback that refuses a bad change with the reason (name, unit, range).
A bad value at start (from ``-p`` or ``--params-file``) raises :class:`StartupError` naming the
parameter, its unit and its range, which :func:`nlg_sim_pkg.nodes.entry_point.run` turns into a
one-line error and a non-zero exit. ``Spec`` and its checks are pure (no ROS): core.parameters.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.parameter import Parameter

from .. import config_files
from ..core import parameters
from ..core.parameters import Spec


class StartupError(RuntimeError):
    """A node cannot start with its parameters or files; the message says why, in one line."""


def descriptor(spec: Spec) -> ParameterDescriptor:
    """The ROS side of a spec: description with unit and range, read_only, and the numeric range."""
    d = ParameterDescriptor(description=spec.describe(), read_only=spec.read_only)
    if isinstance(spec.default, bool) or spec.low is None or spec.high is None:
        return d
    if isinstance(spec.default, float):
        d.floating_point_range = [FloatingPointRange(from_value=float(spec.low), to_value=float(spec.high), step=0.0)]
    elif isinstance(spec.default, int):
        d.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high), step=1)]
    return d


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
            reason = spec.refusal(p.value)
            if reason is not None:
                return SetParametersResult(successful=False, reason=reason)
            proposed[p.name] = p.value
        # after start only: at start the check below refuses the whole set in its own words (here, within
        # the last declaration, the refusal would be reported as that one parameter's)
        if extra_check is not None and len(values) == len(by_name):
            reason = extra_check(proposed)
            if reason is not None:
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)
    for spec in specs:
        try:
            value = node.declare_parameter(spec.name, spec.default, descriptor(spec)).value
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
