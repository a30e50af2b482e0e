"""The saved layout of a replay (``.rbl``, also sent inside the ``.rrd``).

First tab, "Overview", in three columns:
- the five DOFs y, θ, α, Δ, ψ (one panel each, mm and deg);
- lateral acceleration (wheel hub and strut), taxi speed (km/h), runway excitation
  M_αex [kN·m] and F_zex [kN];
- the phase plane θ̇/ω against θ (deg; the last few cycles before the time cursor, a line), the
  peak-vs-speed envelope of |θ| and |ÿ| with the critical speeds (after a ramp), and the runway
  profile under the wheels (both tracks, the wheels at the time cursor in red).
Every time-series panel's vertical range is the data's range over all runs plus a margin
(``plots.axis_range``): nothing is clipped, and the range does not depend on how much of the
recording the viewer has loaded.  With several runs each panel overlays them, one colour a run.
Further tabs hold every raw field of each topic (SI units, as recorded), one small panel a field
(a series of the topic's entity, the others hidden).
The time panel opens on ``sim_time``.
"""

from __future__ import annotations

from dataclasses import dataclass

import rerun as rr
import rerun.blueprint as rrb
import rerun_bindings
from rerun.blueprint.api import create_in_memory_blueprint

from . import plots, spatial
from .send import AGGREGATION, APPLICATION_ID, SIM_TIME, field_entity, topic_entity


@dataclass(frozen=True)
class Run:
    label: str  # "" for a single run
    prefix: str  # entity prefix, "" for a single run
    facts: dict[str, object]
    color: tuple[int, int, int] | None = None  # the run's colour when runs are overlaid


def _union(ranges: list[tuple[float, float]]) -> tuple[float, float]:
    return min(r[0] for r in ranges), max(r[1] for r in ranges)


def _time_axis(runs: list[Run]) -> rrb.TimeAxis | None:
    """The whole run on the horizontal axis (0 to the longest run's end), not the viewer's
    default window (on a 2-minute run, following the end, it showed the last 57 s)."""
    ends = [float(r.facts["end_s"]) for r in runs if "end_s" in r.facts]
    if not ends or max(ends) <= 0:
        return None
    return rrb.TimeAxis(view_range=rrb.TimeRange(start=rrb.TimeRangeBoundary.absolute(seconds=0.0),
                                                 end=rrb.TimeRangeBoundary.absolute(seconds=max(ends))))


def _place(run: Run, d: plots.Derived) -> tuple[str, int | None, int, bool]:
    """(entity, series index or None, series of the entity, a raw table?) of ``d`` in ``run``."""
    where, index, width, raw = run.facts["series"][d.entity]  # type: ignore[index]
    return (topic_entity(where, run.prefix) if raw else run.prefix + where), index, width, raw


def _series_panels(runs: list[Run]) -> tuple[list[rrb.View], list[rrb.View]]:
    """A panel a quantity (``Derived.panel``), every run's series of it.  A series of a table
    entity is shown with ``visible_series`` (the panel's series of that entity only); a raw
    table's series is also given its derived style (colour, width, name, min/max aggregation),
    in this panel only."""
    dofs: list[rrb.View] = []
    axis_x = _time_axis(runs)
    panels: dict[str, list[tuple[Run, plots.Derived]]] = {}
    for d in plots.DERIVED:
        for run in runs:
            if d.entity in run.facts["derived"]:  # type: ignore[operator]
                panels.setdefault(d.panel, []).append((run, d))
    labels = {d.panel: d.label for d in plots.DERIVED}
    dof_panels = {d.panel for d in plots.DERIVED if d.entity.startswith("/plots/dof/")}
    others: list[rrb.View] = []
    several = len(runs) > 1
    for panel, members in panels.items():
        entities: list[str] = []
        shown: dict[str, tuple[int, bool, list[tuple[int, plots.Derived, Run]]]] = {}
        for run, d in members:
            entity, index, width, raw = _place(run, d)
            if entity not in entities:
                entities.append(entity)
            if index is not None:
                shown.setdefault(entity, (width, raw, []))[2].append((index, d, run))
        overrides = {entity: _visible(width, raw, series, several) for entity, (width, raw, series) in shown.items()}
        lo, hi = _union([run.facts["ranges"][d.entity] for run, d in members])  # type: ignore[index]
        dof = panel in dof_panels
        view = rrb.TimeSeriesView(name=labels[panel] if dof else panel, origin="/", contents=entities,
                                  axis_x=axis_x, axis_y=rrb.ScalarAxis(range=(lo, hi)), overrides=overrides,
                                  plot_legend=rrb.PlotLegend(visible=len(members) > 1, corner="LeftTop"))
        (dofs if dof else others).append(view)
    return dofs, others


def _visible(width: int, raw: bool, series: list[tuple[int, plots.Derived, Run]], several: bool) -> rr.SeriesLines:
    """The override of one entity in one panel: only ``series`` visible, the others nameless (the
    legend lists an entity's hidden series too: so they are one blank entry, not the entity's
    other quantities); a raw table's series also styled as derived ones (``plots.line_style``)."""
    mask, names = [False] * width, [""] * width
    colors, widths = [(128, 128, 128)] * width, [1.0] * width
    for index, d, run in series:
        mask[index] = True
        names[index], colors[index], widths[index] = plots.line_style(d, run.color if several else None, run.label)
    if not raw:
        return rr.SeriesLines.from_fields(visible_series=mask, names=names)
    return rr.SeriesLines.from_fields(visible_series=mask, names=names, colors=colors, widths=widths,
                                      aggregation_policy=AGGREGATION)


def _phase_view(runs: list[Run]) -> rrb.View | None:
    have = [r for r in runs if "omega" in r.facts]
    if not have:
        return None
    lim = max(float(r.facts["phase_limit_deg"]) for r in have) * 1.15
    periods = [2 * 3.141592653589793 / float(r.facts["omega"]) for r in have]
    trail = max(float(r.facts["trail_s"]) for r in have)
    freq = ", ".join(f"{1 / p:.2f} Hz" for p in periods)
    return rrb.Spatial2DView(
        name=f"phase plane (dθ/dt)/ω against θ [deg], the last {trail:.2g} s (ω = 2π·{freq})",
        origin="/",
        contents=[plots.PHASE + "/axes/**"] + [r.prefix + plots.PHASE + "/trail" for r in have],
        visual_bounds=rrb.VisualBounds2D(x_range=[-lim, lim], y_range=[-lim, lim]),
        # a trail: the last few periods (at least 50 samples) before the time cursor (scrub to
        # watch the orbit grow or decay), not the whole run on top of itself
        time_ranges=[rrb.VisibleTimeRange(SIM_TIME, start=rrb.TimeRangeBoundary.cursor_relative(seconds=-trail),
                                          end=rrb.TimeRangeBoundary.cursor_relative())],
        background=rrb.Background(color=(255, 255, 255)),
    )


def _peak_views(runs: list[Run]) -> list[rrb.View]:
    if not any("peaks" in r.facts for r in runs):
        return []
    w, h = spatial.PEAK_HALF_WIDTH, spatial.PEAK_HEIGHT
    return [rrb.Spatial2DView(name=f"peak {what} against speed", origin=f"{plots.PEAKS}/{key}",
                              visual_bounds=rrb.VisualBounds2D(x_range=[-1.2 * w, 1.1 * w], y_range=[-1.0 * h, 0.55 * h]),
                              background=rrb.Background(color=(255, 255, 255)))
            for key, what in (("theta", "|θ|"), ("lateral_acceleration", "|ÿ|"))]


def _profile_view(run: Run) -> rrb.View:
    w = plots.PROFILE_HALF_WINDOW
    return rrb.Spatial2DView(
        name=f"runway profile under the wheels, ±{w:g} m (left track blue, right orange)"
             + (f", {run.label}" if run.label else ""),
        origin=run.prefix + plots.PROFILE,
        visual_bounds=rrb.VisualBounds2D(x_range=[-w * 1.08, w * 1.08], y_range=[-0.62 * w, 0.62 * w]),
        background=rrb.Background(color=(255, 255, 255)),
    )


def _raw_tab(run: Run, topic: str, type_name: str, table: list[str], others: list[str]) -> rrb.Container:
    """One small panel a field: a field of the topic's table is its entity with only that
    series visible (``visible_series``), any other field its own entity."""
    entity = topic_entity(topic, run.prefix)
    views = [rrb.TimeSeriesView(name=path, origin=entity, contents=[entity], plot_legend=rrb.PlotLegend(visible=False),
                                overrides={entity: rr.SeriesLines.from_fields(visible_series=[k == j for k in range(len(table))])})
             for j, path in sorted(enumerate(table), key=lambda jp: jp[1])]
    views.extend(rrb.TimeSeriesView(name=path, origin=field_entity(topic, path, run.prefix),
                                    contents=[field_entity(topic, path, run.prefix)], plot_legend=rrb.PlotLegend(visible=False))
                 for path in others)
    run_text = f"{run.label}: " if run.label else ""
    return rrb.Grid(contents=views, name=f"{run_text}{topic} ({type_name.split('/')[-1]}, all fields, SI)")


def build(runs: list[Run]) -> rrb.Blueprint:
    """The layout for one run or several overlaid."""
    dofs, others = _series_panels(runs)
    spatial_views: list[rrb.View | rrb.Container] = []
    shares: list[float] = []
    phase = _phase_view(runs)
    if phase is not None:
        spatial_views.append(phase)
        shares.append(2.8)
    peaks = _peak_views(runs)
    if peaks:
        spatial_views.append(rrb.Horizontal(contents=peaks))
        shares.append(2.4)
    profiled = [r for r in runs if "profile" in r.facts]
    if profiled:
        spatial_views.append(_profile_view(profiled[0]))
        shares.append(1.8)
    columns = [c for c in (rrb.Vertical(contents=dofs) if dofs else None,
                           rrb.Vertical(contents=others) if others else None,
                           rrb.Vertical(contents=spatial_views, row_shares=shares) if spatial_views else None)
               if c is not None]
    tabs: list[rrb.Container | rrb.View] = []
    if columns:
        tabs.append(rrb.Horizontal(contents=columns, name="Overview",
                                   column_shares=[1.0, 1.0, 1.25][: len(columns)]))
    tabs.extend(_raw_tab(run, topic, type_name, table, others)
                for run in runs for topic, type_name, table, others in run.facts["raw"])  # type: ignore[attr-defined]
    return rrb.Blueprint(
        rrb.Tabs(contents=tabs, active_tab=0) if tabs else rrb.Tabs(),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(timeline=SIM_TIME, state="collapsed", play_state="following"),
    )


def send(rec: rr.RecordingStream, bp: rrb.Blueprint) -> bytes:
    """Send ``bp`` into the recording (active and default) and return it encoded as a ``.rbl``
    file holds it: the blueprint logged once (``rec.send_blueprint`` and ``bp.save`` each log it
    anew, ~0.05 s of CPU each on a replay's many raw panels), the way ``rec.send_blueprint`` does
    it (the SDK's in-memory blueprint stream), its bytes also the file's."""
    storage = create_in_memory_blueprint(application_id=APPLICATION_ID, blueprint=bp).storage
    encoded = storage.concat_as_bytes()
    rerun_bindings.send_blueprint(storage, True, True, recording=rec.to_native())
    return encoded
