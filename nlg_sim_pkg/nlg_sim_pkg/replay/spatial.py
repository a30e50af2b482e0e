"""The 2-D views of a replay (Rerun's 2-D views draw no axes of their own, so each draws its axes
with labelled ticks): the phase plane θ against θ̇/ω as a trail, the peak-vs-speed envelope, the
runway profile under the wheels.  View units: +y is drawn upwards (the view's own y points
down, hence the minus signs).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pyarrow as pa
import rerun as rr

from . import plots
from .columns import TopicColumns
from .pacing import pace
from .timelines import SIM_TIME, time_columns

INK, AXIS_GREY = (40, 40, 40), (150, 150, 150)


def send_axes(rec: rr.RecordingStream, entity: str, *, x_extent: float, y_extent: float,
              x_ticks: list[tuple[float, str]], y_ticks: list[tuple[float, str]],
              x_label: str, y_label: str, y_axis_at: float = 0.0,
              x_label_at: tuple[float, float] | None = None, y_from: float | None = None) -> None:
    """Axes with labelled ticks: the horizontal one through y = 0 from -x_extent to x_extent, the
    vertical one at x = ``y_axis_at`` from ``y_from`` (default -y_extent) to y_extent.  Ticks are
    (position in view units, label)."""
    a = y_axis_at
    low = -y_extent if y_from is None else y_from
    axes = np.array([[[-x_extent, 0.0], [x_extent, 0.0]], [[a, -low], [a, -y_extent]]])
    rr.log(entity + "/lines", rr.LineStrips2D(axes, colors=[AXIS_GREY], radii=rr.Radius.ui_points(0.6),
                                              draw_order=50.0), static=True, recording=rec)
    pts = [(x, 0.0) for x, _ in x_ticks] + [(a, -y) for y, _ in y_ticks]
    labels = [label for _, label in x_ticks] + [label for _, label in y_ticks]
    rr.log(entity + "/ticks", rr.Points2D(pts, labels=labels, colors=[INK], radii=rr.Radius.ui_points(2.0),
                                          show_labels=True, draw_order=60.0), static=True, recording=rec)
    x_at = x_label_at if x_label_at is not None else (x_extent, 0.0)
    rr.log(entity + "/names", rr.Points2D([x_at, (a, -y_extent)], labels=[x_label, y_label],
                                          colors=[INK], radii=rr.Radius.ui_points(0.1), show_labels=True,
                                          draw_order=60.0), static=True, recording=rec)


TRAIL_SEND_SEGMENTS = 16384  # trail segments a send_columns call


def strip_array(points: np.ndarray) -> pa.Array:
    """(n strips, m points, xy) -> the Arrow array of n ``LineStrip2D``s of m points at once (the
    SDK's own conversion loops over the strips in Python: ~0.1 s for a 5-minute phase trail)."""
    n, m = points.shape[:2]
    strip = rr.components.LineStrip2DBatch._ARROW_DATATYPE
    xy = pa.array(np.ascontiguousarray(points, dtype=np.float32).reshape(-1))
    at = pa.FixedSizeListArray.from_arrays(xy, type=strip.value_type)
    return pa.ListArray.from_arrays(pa.array(np.arange(0, n * m + 1, m, dtype=np.int32)), at, type=strip)


def send_phase_trail(rec: rr.RecordingStream, entity: str, gear: TopicColumns, epoch: bool, omega: float,
                     trail_s: float, color: tuple[int, int, int], end_ns: int) -> None:
    """θ [deg] against θ̇/ω [deg] (equal scales make a harmonic orbit round) as a line: at each
    kept sample the segment from the previous one, so the view's time range (the last
    ``plots.PHASE_TRAIL_CYCLES`` periods, ``trail_s``, before the cursor) shows the last cycles.
    When the recording goes on after the last state (``end_ns``, other topics), the last trail
    is sent once more at that time, so the view opened at the end (following) still shows it."""
    rows = gear.fields.rows("yaw_angle")
    if rows.size < 2:
        return
    sim = gear.sim_time_ns if rows.size == gear.count else gear.sim_time_ns[rows]
    period = 2 * np.pi / omega
    keep = plots.decimate(rows.size, int(np.ceil(rows.size * plots.median_step_s(sim) / period * plots.PHASE_POINTS_PER_CYCLE)))
    # the kept samples only, gathered from the table's blocks (no whole column beside the bag)
    p = np.column_stack([gear.fields.at("yaw_angle", keep) * plots.DEG,
                         -gear.fields.at("yaw_rate", keep) / omega * plots.DEG]).astype(np.float32)
    segments = np.stack([p[:-1], p[1:]], axis=1)  # (n-1, 2 points, xy)
    rr.log(entity, rr.LineStrips2D.from_fields(colors=[color], radii=rr.Radius.ui_points(1.2), draw_order=30.0),
           static=True, recording=rec)
    at = rows[keep[1:]]
    for a in range(0, len(segments), TRAIL_SEND_SEGMENTS):  # in parts: the SDK's copies stay small
        part = segments[a:a + TRAIL_SEND_SEGMENTS]
        rr.send_columns(entity, indexes=time_columns(gear, at[a:a + TRAIL_SEND_SEGMENTS], epoch, log=False),
                        columns=rr.LineStrips2D.columns(strips=strip_array(part)).partition(np.ones(len(part), dtype=np.int32)),
                        recording=rec)
        pace(rec, part.nbytes + 28 * len(part))
    last_ns = int(sim[-1])
    if end_ns > last_ns:
        tail = segments[sim[keep[1:]] * 1e-9 >= sim[-1] * 1e-9 - trail_s]
        at = np.array([end_ns], dtype=np.int64)
        rr.send_columns(entity, indexes=[rr.TimeColumn(SIM_TIME, duration=at.astype("timedelta64[ns]"))],
                        columns=rr.LineStrips2D.columns(strips=strip_array(tail)).partition([len(tail)]), recording=rec)


def send_phase_axes(rec: rr.RecordingStream, limit_deg: float) -> None:
    step = plots.nice_step(limit_deg / 2.0)
    send_axes(rec, plots.PHASE + "/axes", x_extent=limit_deg * 1.1, y_extent=limit_deg * 1.1,
              x_ticks=plots.ticks(limit_deg * 0.95, step), y_ticks=plots.ticks(limit_deg * 0.95, step),
              x_label="θ [deg]", y_label="(dθ/dt)/ω [deg]")


# The peak-vs-speed panels map speed [km/h] onto ±PEAK_HALF_WIDTH view units and the peak onto
# 0..PEAK_HEIGHT; the blueprint's visual bounds frame that box.
PEAK_HALF_WIDTH, PEAK_HEIGHT = 10.0, 6.0
CRITICAL_COLORS = {"linear": (214, 39, 40), "in gap": (120, 40, 160)}


def send_peaks(rec: rr.RecordingStream, entity: str, curves: Sequence[tuple[str, np.ndarray, np.ndarray, tuple[int, int, int]]],
               speed_range: tuple[float, float], critical: dict[str, Sequence[float]], y_label: str,
               note: str = "") -> None:
    """One peak-vs-speed panel: each curve (name, bin centres [km/h], peaks, colour) as a line,
    the critical speeds inside the range as labelled vertical lines, axes in km/h and the unit,
    ``note`` (every critical speed and where they come from) written at the top."""
    lo, hi = speed_range
    span = max(hi - lo, 1e-9)
    top = max([float(np.max(p)) for _, _, p, _ in curves if p.size] + [1e-12])

    def x(v: np.ndarray | float) -> np.ndarray:
        return (np.asarray(v, dtype=float) - lo) / span * 2 * PEAK_HALF_WIDTH - PEAK_HALF_WIDTH

    ky = 0.8 * PEAK_HEIGHT / top  # the highest peak at 80 % of the panel: room for the labels above
    for i, (name, speeds, peaks, color) in enumerate(curves):
        if speeds.size == 0:
            continue
        line = np.column_stack([x(speeds), -peaks * ky])
        rr.log(f"{entity}/curve/{i}", rr.LineStrips2D([line], colors=[color], radii=rr.Radius.ui_points(1.3),
                                                      labels=[name], show_labels=False, draw_order=30.0),
               static=True, recording=rec)
    strips, colors, labels = [], [], []
    for kind, speeds in critical.items():
        for v in speeds:
            if lo <= v <= hi:
                strips.append([[float(x(v)), 0.0], [float(x(v)), -0.85 * PEAK_HEIGHT]])
                colors.append(CRITICAL_COLORS[kind])
                labels.append(f"V_cr {kind} {v:.0f}")
    if strips:  # the lines, and their labels just above their tops (clear of the axis' ticks)
        rr.log(f"{entity}/critical", rr.LineStrips2D(strips, colors=colors, radii=rr.Radius.ui_points(1.0),
                                                     labels=labels, show_labels=False, draw_order=35.0),
               static=True, recording=rec)
        # right of the line's top (a label is centred on its point; left of it, the axis' ticks)
        rr.log(f"{entity}/critical_labels", rr.Points2D([(s[1][0] + 0.25 * PEAK_HALF_WIDTH, s[1][1] - 0.05 * PEAK_HEIGHT)
                                                         for s in strips],
                                                        labels=labels, colors=colors, radii=rr.Radius.ui_points(0.1),
                                                        show_labels=True, draw_order=60.0),
               static=True, recording=rec)
    if note:
        rr.log(f"{entity}/note", rr.Points2D([(0.0, 0.42 * PEAK_HEIGHT)], labels=[note], colors=[INK],
                                             radii=rr.Radius.ui_points(0.1), show_labels=True, draw_order=60.0),
               static=True, recording=rec)
    v_step = plots.nice_step(span / 2.5)  # 3 to 6 ticks
    first = np.ceil(lo / v_step) * v_step
    x_ticks = [(float(x(v)), f"{v:g}") for v in np.arange(first, hi + 1e-9, v_step)]
    p_step = plots.nice_step(top / 2.0)
    y_ticks = [(v * ky, f"{v:g}") for v in np.arange(p_step, top * 1.0001, p_step)]
    send_axes(rec, f"{entity}/axes", x_extent=PEAK_HALF_WIDTH, y_extent=PEAK_HEIGHT, x_ticks=x_ticks,
              y_ticks=y_ticks, x_label="V [km/h]", y_label=y_label, y_axis_at=-PEAK_HALF_WIDTH,
              x_label_at=(0.75 * PEAK_HALF_WIDTH, 0.2 * PEAK_HEIGHT), y_from=0.0)


PROFILE_SEND_UPDATES = 100  # window positions a send_columns call (~2.5 MB of temporaries beside the bag)


def send_profile(rec: rr.RecordingStream, entity: str, exc: TopicColumns, epoch: bool) -> None:
    """The profile of both tracks within ±W of the wheels, following them: at each of
    ``plots.MARKER_UPDATES`` times a pair of line strips (x: distance from the wheels [m], y:
    elevation, scaled so the profile fills the panel, ticks in mm); the wheels are the red line at 0."""
    rows, xs = exc.fields["distance"]
    if xs.size == 0:
        return
    np.maximum.accumulate(xs, out=xs)  # distance never decreases; guard np.interp against noise
    w = plots.PROFILE_HALF_WINDOW
    tracks = ("left_elevation", "right_elevation")  # [m], read from the table's blocks a window's rows at a time
    zmax = max(max(float(np.max(np.abs(exc.fields.between(z, a, a + 65536)))) for a in range(0, xs.size, 65536))
               for z in tracks) * 1e3
    zmax = max(zmax, 1e-6)
    k_mm = 0.42 * w / zmax  # view units per mm
    offsets = np.linspace(-w, w, plots.PROFILE_WINDOW_POINTS)
    upd = plots.decimate(xs.size, plots.MARKER_UPDATES)
    strips = entity + "/tracks"
    rr.log(strips, rr.LineStrips2D.from_fields(colors=[plots.LEFT_COLOR, plots.RIGHT_COLOR],
                                               radii=rr.Radius.ui_points(1.5), draw_order=40.0),
           static=True, recording=rec)
    for part in range(0, upd.size, PROFILE_SEND_UPDATES):  # a few parts: small temporaries beside the tables
        at = upd[part:part + PROFILE_SEND_UPDATES]
        # the windows of these positions at once: beyond the recorded distance the points stop at its end
        grid = np.clip(xs[at, None] + offsets[None, :], xs[0], xs[-1])
        # the rows the windows reach, and one beyond each end: np.interp brackets each point by
        # the same two samples as over the whole run
        lo = max(int(np.searchsorted(xs, grid.min(), "left")) - 1, 0)
        hi = min(int(np.searchsorted(xs, grid.max(), "right")) + 1, xs.size)
        windows = np.empty((at.size, 2, offsets.size, 2), dtype=np.float32)  # (left, right) a position
        windows[..., 0] = (grid - xs[at, None])[:, None, :]
        for k, z in enumerate(tracks):
            windows[:, k, :, 1] = np.interp(grid, xs[lo:hi], exc.fields.between(z, lo, hi)) * (-1e3 * k_mm)
        rr.send_columns(strips, indexes=time_columns(exc, rows[at], epoch, log=False),
                        columns=rr.LineStrips2D.columns(strips=strip_array(windows.reshape(-1, offsets.size, 2)))
                        .partition([2] * at.size), recording=rec)
        pace(rec, windows.nbytes + 28 * at.size)
    del xs
    h = 0.5 * w
    rr.log(entity + "/wheels", rr.LineStrips2D([[[0.0, -h], [0.0, h]]], colors=[plots.WHEEL_COLOR],
                                               radii=rr.Radius.ui_points(1.5), labels=["wheels"],
                                               show_labels=False, draw_order=45.0),
           static=True, recording=rec)
    zstep = plots.nice_step(zmax / 2.0)
    send_axes(rec, entity + "/axes", x_extent=w, y_extent=h,
              x_ticks=[(v, f"{v:g} m") for v, _ in plots.ticks(w * 0.9, plots.nice_step(w / 2.0))],
              y_ticks=[(v * k_mm, f"{v:g}") for v, _ in plots.ticks(zmax, zstep)],
              x_label="distance from the wheels [m]", y_label="elevation [mm]", y_axis_at=-w,
              x_label_at=(0.5 * w, 0.3 * w))
