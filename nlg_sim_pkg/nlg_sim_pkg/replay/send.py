"""Columns -> Rerun: every numeric field of every topic as a ``Scalars`` time series, one
``rr.send_columns`` call per field (no per-message ``log``), plus the derived views of ``plots``.

Timelines: ``sim_time`` (a duration from the first sim stamp, see ``columns``) and ``log_time``
(the bag's log time: a timestamp when it is wall-clock time, a duration when the recorder logged
sim-clock time that starts near 0).
"""

from __future__ import annotations

import numpy as np
import rerun as rr

from . import plots
from .columns import TopicColumns

APPLICATION_ID = "nlg_sim"
SIM_TIME, LOG_TIME = "sim_time", "log_time"
EPOCH_THRESHOLD_NS = 10**17  # log times beyond ~1973 are wall-clock dates, before: a sim clock


def field_entity(topic: str, path: str) -> str:
    """``/gear/state`` + ``header.stamp`` -> ``/gear/state/header/stamp`` (parts escaped)."""
    parts = [p for p in topic.strip("/").split("/") if p]
    for segment in path.split("/"):
        parts.extend(p for p in segment.split(".") if p)
    return rr.new_entity_path(parts)


def _times(topic: TopicColumns, rows: np.ndarray | None, log_is_epoch: bool) -> list[rr.TimeColumn]:
    sim = topic.sim_time_ns if rows is None else topic.sim_time_ns[rows]
    log = topic.log_time_ns if rows is None else topic.log_time_ns[rows]
    log_col = (rr.TimeColumn(LOG_TIME, timestamp=log.astype("datetime64[ns]")) if log_is_epoch
               else rr.TimeColumn(LOG_TIME, duration=log.astype("timedelta64[ns]")))
    return [rr.TimeColumn(SIM_TIME, duration=sim.astype("timedelta64[ns]")), log_col]


def log_is_epoch(topics: dict[str, TopicColumns]) -> bool:
    return any(t.count and int(t.log_time_ns.max()) > EPOCH_THRESHOLD_NS for t in topics.values())


def new_recording() -> rr.RecordingStream:
    """A recording of ``APPLICATION_ID`` whose only timelines are ours (the SDK's own ``log_time``
    and ``log_tick`` would clash with the bag's ``log_time`` and mean nothing in a replay)."""
    rec = rr.RecordingStream(APPLICATION_ID)
    rec.set_log_time_enabled(False)
    rec.set_log_tick_enabled(False)
    return rec


def send_fields(rec: rr.RecordingStream, topics: dict[str, TopicColumns]) -> int:
    """Every numeric field as a time series under its topic; returns the number of entities."""
    epoch = log_is_epoch(topics)
    n = 0
    for topic in topics.values():
        every = np.arange(topic.count)
        shared = _times(topic, None, epoch)  # one pair of time columns for the fields in every message
        for path, (rows, values) in topic.fields.items():
            full = rows.size == topic.count and np.array_equal(rows, every)
            rr.send_columns(field_entity(topic.topic, path), indexes=shared if full else _times(topic, rows, epoch),
                            columns=rr.Scalars.columns(scalars=values), recording=rec)
            n += 1
        rec.flush()  # bounded memory: the SDK holds what it has not written (one topic at most, not the bag)
    return n


def facts(topics: dict[str, TopicColumns]) -> dict[str, object]:
    """What the derived views and the blueprint need to know before sending: which views have
    data, ω of the phase plane, the extent of the phase plane and of the runway profile."""
    out: dict[str, object] = {"derived": [d.entity for d in plots.DERIVED
                                          if d.topic in topics and d.field in topics[d.topic].fields]}
    gear = topics.get(plots.GEAR)
    if gear is not None and {"lateral_deflection", "lateral_velocity"} <= set(gear.fields):
        rows, y = gear.fields["lateral_deflection"]
        omega = plots.dominant_angular_frequency(gear.sim_time_ns[rows] * 1e-9, y)
        y_dot = gear.fields["lateral_velocity"][1]
        out["omega"] = omega
        out["phase_limit_mm"] = max(float(np.max(np.abs(y))) if y.size else 0.0,
                                    float(np.max(np.abs(y_dot))) / omega if y.size else 0.0, 1e-9) * 1e3
    exc = topics.get(plots.EXCITATION)
    if exc is not None and {"distance", "left_elevation", "right_elevation"} <= set(exc.fields):
        x = exc.fields["distance"][1]
        z = np.concatenate([exc.fields["left_elevation"][1], exc.fields["right_elevation"][1]]) * 1e3
        out["profile"] = {"x_min": float(x.min()), "x_max": float(x.max()),
                          "z_min": float(z.min()), "z_max": float(z.max())}
    return out


def send_derived(rec: rr.RecordingStream, topics: dict[str, TopicColumns], known: dict[str, object]) -> None:
    """The /plots views (engineering units, phase plane, runway profile) for the topics present."""
    epoch = log_is_epoch(topics)
    for d in plots.DERIVED:
        topic = topics.get(d.topic)
        if topic is None or d.field not in topic.fields:
            continue
        rows, values = topic.fields[d.field]
        rr.log(d.entity, rr.SeriesLines(names=d.label, colors=d.color, widths=1.5), static=True, recording=rec)
        rr.send_columns(d.entity, indexes=_times(topic, rows, epoch),
                        columns=rr.Scalars.columns(scalars=values * d.scale), recording=rec)
    rec.flush()  # bounded memory, as in send_fields
    if "omega" in known:
        _send_phase_plane(rec, topics[plots.GEAR], epoch, float(known["omega"]), float(known["phase_limit_mm"]))
        rec.flush()
    if "profile" in known:
        _send_profile(rec, topics[plots.EXCITATION], epoch)


def _gradient(n: int) -> np.ndarray:
    """Colours from light blue (start) to dark red (end): the direction of time in the phase plane."""
    s = np.linspace(0.0, 1.0, n)[:, None]
    start, end = np.array([158, 202, 225]), np.array([165, 15, 21])
    rgb = (start + (end - start) * s).astype(np.uint8)
    return np.hstack([rgb, np.full((n, 1), 255, np.uint8)])


def _send_phase_plane(rec: rr.RecordingStream, gear: TopicColumns, epoch: bool, omega: float, limit: float) -> None:
    rows, y = gear.fields["lateral_deflection"]
    _, y_dot = gear.fields["lateral_velocity"]
    # x: y [mm]; vertical: ẏ/ω [mm] (equal scales make a harmonic orbit round), up positive
    # (2-D views point +y down, hence the minus sign).
    positions = np.column_stack([y * 1e3, -y_dot / omega * 1e3])
    traj = plots.PHASE + "/trajectory"
    rr.log(traj, rr.Points2D.from_fields(radii=rr.Radius.ui_points(1.5)), static=True, recording=rec)
    rr.send_columns(traj, indexes=_times(gear, rows, epoch),
                    columns=rr.Points2D.columns(positions=positions, colors=_gradient(len(y))), recording=rec)
    step = plots.nice_step(limit / 2.0)
    _send_axes(rec, plots.PHASE + "/axes", x_extent=limit * 1.1, y_extent=limit * 1.1,
               x_ticks=plots.ticks(limit * 0.95, step), y_ticks=plots.ticks(limit * 0.95, step),
               x_label="y [mm]", y_label="ẏ/ω [mm]")


def _send_axes(rec: rr.RecordingStream, entity: str, *, x_extent: float, y_extent: float,
               x_ticks: list[tuple[float, str]], y_ticks: list[tuple[float, str]],
               x_label: str, y_label: str, y_axis_at: float = 0.0,
               x_label_at: tuple[float, float] | None = None) -> None:
    """Axes with labelled ticks (2-D views draw no axes of their own): the horizontal one through
    y = 0, the vertical one at x = ``y_axis_at``.  Ticks are (position in view units, label); +y
    is drawn upwards (the view's own y points down)."""
    ink = (40, 40, 40)
    a = y_axis_at
    axes = np.array([[[-x_extent, 0.0], [x_extent, 0.0]], [[a, -y_extent], [a, y_extent]]])
    rr.log(entity + "/lines", rr.LineStrips2D(axes, colors=[(150, 150, 150)], radii=rr.Radius.ui_points(0.6),
                                              draw_order=50.0), static=True, recording=rec)
    pts = [(x, 0.0) for x, _ in x_ticks] + [(a, -y) for y, _ in y_ticks]
    labels = [label for _, label in x_ticks] + [label for _, label in y_ticks]
    rr.log(entity + "/ticks", rr.Points2D(pts, labels=labels, colors=[ink], radii=rr.Radius.ui_points(2.0),
                                          show_labels=True, draw_order=60.0), static=True, recording=rec)
    x_at = x_label_at if x_label_at is not None else (x_extent, 0.0)
    rr.log(entity + "/names", rr.Points2D([x_at, (a, -y_extent)], labels=[x_label, y_label],
                                          colors=[ink], radii=rr.Radius.ui_points(0.1), show_labels=True,
                                          draw_order=60.0), static=True, recording=rec)


def _send_profile(rec: rr.RecordingStream, exc: TopicColumns, epoch: bool) -> None:
    """The profile of both tracks within ±W of the wheels, following them: at each of
    ``plots.MARKER_UPDATES`` times a pair of line strips (x: distance from the wheels [m], y:
    elevation, scaled so the profile fills the panel, ticks in mm); the wheels are the red line at 0."""
    rows, x = exc.fields["distance"]
    if x.size == 0:
        return
    xs = np.maximum.accumulate(x)  # distance never decreases; guard np.interp against noise
    zl, zr = exc.fields["left_elevation"][1] * 1e3, exc.fields["right_elevation"][1] * 1e3
    w = plots.PROFILE_HALF_WINDOW
    zmax = max(float(np.max(np.abs(np.concatenate([zl, zr])))), 1e-6)
    k = 0.42 * w / zmax  # view units per mm
    offsets = np.linspace(-w, w, plots.PROFILE_WINDOW_POINTS)
    upd = plots.decimate(x.size, plots.MARKER_UPDATES)
    strips = []
    for i in upd:
        grid = xs[i] + offsets
        inside = (grid >= xs[0]) & (grid <= xs[-1])
        g = grid[inside]
        if g.size < 2:
            g, inside = np.array([xs[i], xs[i]]), np.zeros_like(offsets, bool)
            rel = np.zeros(2)
        else:
            rel = offsets[inside]
        for z in (zl, zr):
            strips.append(np.column_stack([rel, -np.interp(g, xs, z) * k]))
    tracks = plots.PROFILE + "/tracks"
    rr.log(tracks, rr.LineStrips2D.from_fields(colors=[plots.LEFT_COLOR, plots.RIGHT_COLOR],
                                               radii=rr.Radius.ui_points(1.5), draw_order=40.0),
           static=True, recording=rec)
    rr.send_columns(tracks, indexes=_times(exc, rows[upd], epoch),
                    columns=rr.LineStrips2D.columns(strips=strips).partition([2] * upd.size), recording=rec)
    h = 0.5 * w
    rr.log(plots.PROFILE + "/wheels", rr.LineStrips2D([[[0.0, -h], [0.0, h]]], colors=[plots.WHEEL_COLOR],
                                                      radii=rr.Radius.ui_points(1.5), labels=["wheels"],
                                                      show_labels=False, draw_order=45.0),
           static=True, recording=rec)
    zstep = plots.nice_step(zmax / 2.0)
    _send_axes(rec, plots.PROFILE + "/axes", x_extent=w, y_extent=h,
               x_ticks=[(v, f"{v:g} m") for v, _ in plots.ticks(w * 0.9, plots.nice_step(w / 2.0))],
               y_ticks=[(v * k, f"{v:g}") for v, _ in plots.ticks(zmax, zstep)],
               x_label="distance from the wheels [m]", y_label="elevation [mm]", y_axis_at=-w,
               x_label_at=(0.5 * w, 0.3 * w))
