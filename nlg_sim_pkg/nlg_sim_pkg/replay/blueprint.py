"""The saved layout of a replay (``.rbl``, also sent inside the ``.rrd``).

First tab, "Overview", in three columns:
- the five DOFs y, θ, α, Δ, ψ (one panel each, mm and deg);
- lateral acceleration (strut and wheel hub), taxi speed (km/h), runway excitation
  M_αex [kN·m] and F_zex [kN];
- the phase plane ẏ/ω against y (mm; coloured light to dark along time, shown up to the time
  cursor) and the runway profile under the wheels (both tracks, elevation [mm] against
  distance [m], the wheels' position at the time cursor in red).
Further tabs hold every raw field of each topic (SI units, as recorded), one small panel a field.
The time panel opens on ``sim_time``.
"""

from __future__ import annotations

from pathlib import Path

import rerun.blueprint as rrb

from . import plots
from .columns import TopicColumns
from .send import APPLICATION_ID, SIM_TIME, field_entity


def _series_panels(available: set[str]) -> tuple[list[rrb.View], list[rrb.View]]:
    dofs: list[rrb.View] = []
    others: dict[str, list[str]] = {}
    for d in plots.DERIVED:
        if d.entity not in available:
            continue
        if d.entity.startswith("/plots/dof/"):
            dofs.append(rrb.TimeSeriesView(name=d.label, origin=d.entity, contents=[d.entity],
                                           plot_legend=rrb.PlotLegend(visible=False)))
        else:
            others.setdefault(d.panel, []).append(d.entity)
    views = [rrb.TimeSeriesView(name=panel, origin="/", contents=entities,
                                plot_legend=rrb.PlotLegend(visible=len(entities) > 1, corner="LeftTop"))
             for panel, entities in others.items()]
    return dofs, views


def _phase_view(facts: dict[str, object]) -> rrb.View:
    omega = float(facts["omega"])
    lim = float(facts["phase_limit_mm"]) * 1.15
    return rrb.Spatial2DView(
        name=f"phase plane: ẏ/ω against y [mm] (ω = 2π·{omega / (2 * 3.141592653589793):.2f} Hz)",
        origin=plots.PHASE,
        visual_bounds=rrb.VisualBounds2D(x_range=[-lim, lim], y_range=[-lim, lim]),
        # the whole trajectory up to the time cursor (scrub to watch the orbit grow or decay)
        time_ranges=[rrb.VisibleTimeRange(SIM_TIME, start=rrb.TimeRangeBoundary.infinite(),
                                          end=rrb.TimeRangeBoundary.cursor_relative())],
        background=rrb.Background(color=(255, 255, 255)),
    )


def _profile_view(facts: dict[str, object]) -> rrb.View:
    w = plots.PROFILE_HALF_WINDOW
    return rrb.Spatial2DView(
        name=f"runway profile under the wheels, ±{w:g} m (left track blue, right orange)",
        origin=plots.PROFILE,
        visual_bounds=rrb.VisualBounds2D(x_range=[-w * 1.08, w * 1.08], y_range=[-0.62 * w, 0.62 * w]),
        background=rrb.Background(color=(255, 255, 255)),
    )


def _raw_tab(topic: TopicColumns) -> rrb.Container:
    views = [rrb.TimeSeriesView(name=f"{path}", origin=field_entity(topic.topic, path),
                                contents=[field_entity(topic.topic, path)], plot_legend=rrb.PlotLegend(visible=False))
             for path in sorted(topic.fields)]
    return rrb.Grid(contents=views, name=f"{topic.topic} ({topic.type_name.split('/')[-1]}, all fields, SI)")


def build(topics: dict[str, TopicColumns], facts: dict[str, object]) -> rrb.Blueprint:
    available = set(facts.get("derived", []))  # type: ignore[arg-type]
    dofs, others = _series_panels(available)
    spatial = []
    if "omega" in facts:
        spatial.append(_phase_view(facts))
    if "profile" in facts:
        spatial.append(_profile_view(facts))
    columns = [c for c in (rrb.Vertical(contents=dofs) if dofs else None,
                           rrb.Vertical(contents=others) if others else None,
                           rrb.Vertical(contents=spatial, row_shares=[3, 2][: len(spatial)]) if spatial else None)
               if c is not None]
    tabs: list[rrb.Container | rrb.View] = []
    if columns:
        tabs.append(rrb.Horizontal(contents=columns, name="Overview",
                                   column_shares=[1.0, 1.0, 1.25][: len(columns)]))
    tabs.extend(_raw_tab(t) for t in topics.values() if t.fields)
    return rrb.Blueprint(
        rrb.Tabs(contents=tabs, active_tab=0) if tabs else rrb.Tabs(),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(timeline=SIM_TIME, state="collapsed", play_state="following"),
    )


def save(bp: rrb.Blueprint, path: Path) -> None:
    bp.save(APPLICATION_ID, str(path))
