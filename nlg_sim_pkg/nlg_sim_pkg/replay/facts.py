"""What the views of a run need to know, computed from its columns without Rerun: which derived
views have data, where each is sent (``series_places``) and their
vertical ranges, ω and the extent of the phase plane, the peak-vs-speed envelope of a ramp, each
topic's raw fields.  Small enough to keep once the columns are gone (the blueprint is built
from it when every run is sent)."""

from __future__ import annotations

import numpy as np

from . import plots
from .columns import TopicColumns


def derived_values(topics: dict[str, TopicColumns], d: plots.Derived) -> tuple[np.ndarray, np.ndarray] | None:
    topic = topics.get(d.topic)
    if topic is None or d.field not in topic.fields:
        return None
    return topic.fields[d.field]


def _abs_max(x: np.ndarray) -> float:
    """max |x| (0 when empty) without an array of |x|: the same number."""
    return max(float(x.max()), -float(x.min())) if x.size else 0.0


def series_places(topics: dict[str, TopicColumns]) -> dict[str, tuple[str, int | None, int, bool]]:
    """Where each derived series present is sent (see ``plots.TABLE_ENTITY``): ``d.entity`` ->
    (the entity under the run's prefix, or the topic whose raw table holds it; the series' index
    in that entity, None for a one-series entity; how many series the entity has; whether it is
    the raw table)."""
    out: dict[str, tuple[str, int | None, int, bool]] = {}
    for name, group in plots.TABLE_ENTITY.items():
        topic = topics.get(name)
        if topic is None or not topic.count:
            continue
        scaled, same = plots.table_views(name, topic.names)
        out.update((d.entity, (group, j, len(scaled), False)) for j, d in enumerate(scaled))
        out.update((d.entity, (name, topic.names.index(d.field), len(topic.names), True)) for d in same)
    for d in plots.DERIVED:
        if d.entity not in out and derived_values(topics, d) is not None:
            out[d.entity] = (d.entity, None, 1, False)
    return out


def facts(topics: dict[str, TopicColumns]) -> dict[str, object]:
    """What the derived views and the blueprint need to know, small enough to keep once the
    columns are gone: which views have data and their ranges, ω and extent of the phase plane,
    the peak-vs-speed envelope of a ramp, the raw fields of each topic."""
    ends = [int(t.sim_time_ns.max()) for t in topics.values() if t.count]
    out: dict[str, object] = {"derived": [], "ranges": {}, "series": series_places(topics),
                              "end_s": max(ends) * 1e-9 if ends else 0.0}
    for d in plots.DERIVED:
        found = derived_values(topics, d)
        if found is not None:
            out["derived"].append(d.entity)  # type: ignore[union-attr]
            out["ranges"][d.entity] = plots.axis_range(found[1] * d.scale)  # type: ignore[index]
    gear = topics.get(plots.GEAR)
    have = set(gear.fields) if gear is not None else set()
    theta_rows, theta = gear.fields["yaw_angle"] if "yaw_angle" in have else (None, None)  # type: ignore[union-attr]
    if theta is not None and "yaw_rate" in have:
        theta_dot = gear.fields["yaw_rate"][1]  # type: ignore[union-attr]
        omega = plots.rms_angular_frequency(theta, theta_dot)
        out["omega"] = omega
        sim = gear.sim_time_ns if theta_rows.size == gear.count else gear.sim_time_ns[theta_rows]  # type: ignore[union-attr]
        dt = plots.median_step_s(sim)
        out["trail_s"] = max(plots.PHASE_TRAIL_CYCLES * 2 * np.pi / omega, plots.PHASE_TRAIL_MIN_SAMPLES * dt)
        out["phase_limit_deg"] = max(_abs_max(theta), _abs_max(theta_dot) / omega if theta.size else 0.0, 1e-9) * plots.DEG
        del theta_dot
    if theta is not None and {"speed", "lateral_acceleration"} <= have:
        speed_rows, speed = gear.fields["speed"]  # type: ignore[union-attr]
        kmh = speed * 3.6
        if kmh.size and float(np.ptp(kmh)) >= plots.PEAK_MIN_SPAN_KMH and np.array_equal(speed_rows, theta_rows):
            out["peaks"] = {
                "speed_range": (float(kmh.min()), float(kmh.max())),
                "theta": plots.peak_envelope(kmh, theta * plots.DEG),
                "lateral_acceleration": plots.peak_envelope(kmh, gear.fields["lateral_acceleration"][1]),  # type: ignore[union-attr]
            }
    exc = topics.get(plots.EXCITATION)
    if exc is not None and {"distance", "left_elevation", "right_elevation"} <= set(exc.fields):
        out["profile"] = True
    # the raw tabs: per topic its table's fields (in table order) and its other fields
    out["raw"] = [(t.topic, t.type_name, list(t.names), sorted(t.sparse)) for t in topics.values() if len(t.fields)]
    return out
