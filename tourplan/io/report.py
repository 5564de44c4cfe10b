"""plan.html: a mission report that opens anywhere, offline (a ship has no network).

One file with everything embedded (plotly's figure and its bundled plotly.js, the styles):
the map of paths, visibility disks and targets (pan, zoom, equal axes), what each target
needs and got and who served it on hover, a time slider that moves the vehicles along their
paths, the per-vehicle table and the solver's record. plotly is imported only here, only when
a report is written.
"""

from __future__ import annotations

import math
from html import escape

import numpy as np

from ..geometry.polyline import segment_lengths
from ..tours import Plan
from ..verification import collected_information

__all__ = ["report_html", "vehicle_positions", "SLIDER_STEPS"]

# Slider positions from t = 0 to t_f (the vehicles' markers are placed at each).
SLIDER_STEPS = 101
# plotly's D3 palette is matplotlib's tab10: a vehicle has the colour it has in plan.png.
_TARGET_COLOUR, _SHORT_COLOUR, _DISK_COLOUR = "#222222", "#d62728", "rgba(31, 119, 180, 0.12)"
# Targets are labelled with their ids on the map up to this many (beyond, hover tells).
_LABELLED_TARGETS = 40
# Values of a list shown in the solver table (plan.json has them all).
_LISTED = 12
# A solver record longer than this is folded (click to open).
_UNFOLDED_ROWS = 60
# A vehicle's share of a target's information is named in the hover from 0.1 % up.
_SHARE_SHOWN = 1e-3

_STYLE = """
body { font-family: system-ui, sans-serif; margin: 1.5em; color: #222; }
h1 { font-size: 1.4em; margin-bottom: 0.2em; }
p.summary { margin-top: 0.2em; }
p.alarm { color: #b00; font-weight: bold; }
table { border-collapse: collapse; margin: 0.5em 0 1.5em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: left; vertical-align: top; }
td.number { text-align: right; font-variant-numeric: tabular-nums; }
th { background: #f2f2f2; white-space: nowrap; }
"""


def _number(value: float, digits: int = 6) -> str:
    return "n/a" if math.isnan(value) else f"{value:.{digits}g}"


def _percent(fraction: float) -> str:
    """+0.005 %, +12 %, +3,690 %: significant digits without an exponent."""
    percent = 100.0 * fraction
    if not math.isfinite(percent):
        return _number(percent)
    return f"{percent:+.3g} %" if abs(percent) < 1000 else f"{percent:+,.0f} %"


def _vehicle_paths(plan: Plan) -> dict[str, np.ndarray]:
    """Every vehicle's polyline; one without a tour stays at its start (as verify has it)."""
    paths = plan.paths
    return {v.id: paths.get(v.id, np.array([v.start], dtype=float)) for v in plan.mission.vehicles}


def _clocks(plan: Plan, paths: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Time at each vertex of each path: arc length / speed."""
    speeds = {v.id: v.speed for v in plan.mission.vehicles}
    return {vid: np.concatenate([[0.0], np.cumsum(segment_lengths(points))]) / speeds[vid]
            for vid, points in paths.items()}


def vehicle_positions(plan: Plan, times: np.ndarray) -> dict[str, np.ndarray]:
    """Where each vehicle is at each of `times` (s): (len(times), 2) per vehicle id, flying
    its polyline at its speed and staying at its last point once done."""
    paths = _vehicle_paths(plan)
    clocks = _clocks(plan, paths)
    times = np.asarray(times, dtype=float)
    return {vid: np.column_stack([np.interp(times, clocks[vid], points[:, 0]),
                                  np.interp(times, clocks[vid], points[:, 1])])
            for vid, points in paths.items()}


def _where(plan: Plan, points: np.ndarray) -> list[str]:
    """Each point as hover text: x, y in metres, and latitude, longitude when geolocated."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    lines = [f"x {x:.1f} m, y {y:.1f} m" for x, y in points]
    if plan.mission.frame is not None:
        lonlat = plan.mission.frame.to_lonlat(points)
        lines = [f"{line}<br>lat {lat:.7f}°, lon {lon:.7f}°"
                 for line, (lon, lat) in zip(lines, lonlat, strict=True)]
    return lines


def _contributions(plan: Plan, paths: dict[str, np.ndarray]) -> np.ndarray:
    """(vehicles, targets): nats each vehicle's path collects about each target, by the same
    integrator that verified the plan."""
    mission = plan.mission
    return np.array([collected_information(mission.sensor, paths[v.id], v.gain,
                                           mission.positions, mission.visibility)
                     for v in mission.vehicles]).reshape(len(mission.vehicles), -1)


def _shares(vehicle_ids: list[str], nats: np.ndarray) -> str:
    """Who collected a target's information: the largest shares, in percent."""
    if np.isinf(nats).any():  # a path through the target itself (low-snr's 1/r^4)
        return ", ".join(escape(vehicle_ids[i]) for i in np.flatnonzero(np.isinf(nats))) + (
            " (unbounded: the path runs through the target)")
    total = nats.sum()
    return ", ".join(f"{escape(vehicle_ids[i])} {100 * nats[i] / total:.3g} %"
                     for i in np.argsort(-nats)[:3] if nats[i] >= _SHARE_SHOWN * total > 0)


def _target_hovers(plan: Plan, paths: dict[str, np.ndarray]) -> list[str]:
    mission, result = plan.mission, plan.verification
    vehicle_ids = [v.id for v in mission.vehicles]
    visits: dict[str, list[str]] = {}
    for tour in plan.tours:
        for rank, tid in enumerate(tour.target_ids, start=1):
            visits.setdefault(tid, []).append(
                f"{escape(tour.vehicle_id)} (visit {rank} of {len(tour.target_ids)})")
    shares = _contributions(plan, paths)
    where = _where(plan, mission.positions)
    radii = plan.disk_radii
    hovers = []
    for j, target in enumerate(mission.targets):
        required, collected = float(result.required[j]), float(result.collected[j])
        margin = collected / required - 1.0
        verdict = "satisfied" if result.satisfied[j] else "<b>NOT satisfied</b>"
        by = _shares(vehicle_ids, shares[:, j])
        lines = [f"<b>target {escape(target.id)}</b>", where[j],
                 f"required {_number(required)} nats",
                 f"collected {_number(collected)} nats ({verdict})",
                 f"collected / required {_number(collected / required)} "
                 f"(margin {_percent(margin)})",
                 "served by " + ("; ".join(visits[target.id]) if target.id in visits
                                 else "no visit (collected in passing)"),
                 f"collected by {by}" if by else "collected by no vehicle",
                 f"k {_number(target.k)} m" + (
                     "" if radii is None else f", disk radius {_number(float(radii[j]), 4)} m")]
        hovers.append("<br>".join(lines))
    return hovers


def _disk_outline(plan: Plan) -> tuple[list[float | None], list[float | None]]:
    """All visibility disks as one trace: rings separated by gaps (plotly fills each)."""
    from ..geometry import disk_polygons  # shapely stays in the geometry module

    xs: list[float | None] = []
    ys: list[float | None] = []
    if plan.disk_radii is None:
        return xs, ys
    for ring in disk_polygons(plan.mission.positions, plan.disk_radii):
        if ring is not None:
            xs += [x for x, _ in ring] + [None]
            ys += [y for _, y in ring] + [None]
    return xs, ys


def _moving_vehicles(plan: Plan, paths: dict[str, np.ndarray],
                     colours: dict[str, str]) -> tuple[list[dict], list[dict], dict]:
    """The vehicles' markers at each slider step: (their trace at t = 0, one frame per step
    that moves only that trace, the slider and play/pause buttons as layout)."""
    times = np.linspace(0.0, plan.mission_time, SLIDER_STEPS)
    where = vehicle_positions(plan, times)
    ids = list(paths)

    def markers(step: int) -> dict:
        points = np.array([where[vid][step] for vid in ids])
        return dict(
            type="scatter", x=points[:, 0], y=points[:, 1], mode="markers+text",
            text=[escape(vid) for vid in ids], textposition="top center",
            name="vehicles at the slider's time",
            marker=dict(color=[colours[vid] for vid in ids], size=13, symbol="diamond",
                        line=dict(color="black", width=1)),
            hovertext=[f"<b>{escape(vid)}</b> at t {times[step]:.1f} s<br>{place}"
                       for vid, place in zip(ids, _where(plan, points), strict=True)],
            hoverinfo="text")

    frames = [dict(name=str(step), data=[markers(step)]) for step in range(SLIDER_STEPS)]
    still = dict(mode="immediate", frame=dict(duration=0, redraw=False),
                 transition=dict(duration=0))
    play = dict(frame=dict(duration=60, redraw=False), transition=dict(duration=0),
                fromcurrent=True)
    layout = dict(
        sliders=[dict(active=0, currentvalue=dict(prefix="t = ", suffix=" s", xanchor="right"),
                      pad=dict(t=40), len=0.88, x=0.12,
                      steps=[dict(label=f"{t:.0f}", method="animate", args=[[str(step)], still])
                             for step, t in enumerate(times)])],
        updatemenus=[dict(type="buttons", direction="left", x=0.0, y=0.0, xanchor="left",
                          yanchor="top", pad=dict(t=50),
                          buttons=[dict(label="play", method="animate", args=[None, play]),
                                   dict(label="pause", method="animate",
                                        args=[[None], still])])])
    return [markers(0)], frames, layout


def _figure(plan: Plan) -> dict:
    """The plotly figure as its documented dict (data, layout, frames): built without
    plotly's per-value validation, which took seconds for a few hundred targets."""
    from plotly.colors import qualitative

    mission, result = plan.mission, plan.verification
    paths = _vehicle_paths(plan)
    clocks = _clocks(plan, paths)
    colours = {v.id: qualitative.D3[i % len(qualitative.D3)]
               for i, v in enumerate(mission.vehicles)}
    data: list[dict] = []
    disk_x, disk_y = _disk_outline(plan)
    if disk_x:
        data.append(dict(type="scatter", x=disk_x, y=disk_y, mode="lines", fill="toself",
                         fillcolor=_DISK_COLOUR,
                         line=dict(color="rgba(31, 119, 180, 0.5)", width=0.7),
                         hoverinfo="skip", name="visibility disks"))
    for vid, points in paths.items():
        hover = [f"<b>{escape(vid)}</b> at t {t:.1f} s<br>{place}"
                 for t, place in zip(clocks[vid], _where(plan, points), strict=True)]
        ends = np.zeros(len(points))
        ends[[0, -1]] = 10  # the start (square) and the end (cross) marked, as in plan.png
        data.append(dict(type="scatter", x=points[:, 0], y=points[:, 1], mode="lines+markers",
                         line=dict(color=colours[vid], width=2), name=f"path of {escape(vid)}",
                         marker=dict(size=ends, symbol=["square"] + ["x"] * (len(points) - 1),
                                     color=colours[vid], line=dict(color="white", width=1)),
                         hovertext=hover, hoverinfo="text"))
    hovers = np.array(_target_hovers(plan, paths), dtype=object)
    positions = mission.positions
    labelled = len(mission.targets) <= _LABELLED_TARGETS
    for label, chosen, colour in (("targets", result.satisfied, _TARGET_COLOUR),
                                  ("targets NOT satisfied", ~result.satisfied, _SHORT_COLOUR)):
        if chosen.any():
            data.append(dict(type="scatter", x=positions[chosen, 0], y=positions[chosen, 1],
                             mode="markers+text" if labelled else "markers",
                             text=[escape(t.id) for t, c in zip(mission.targets, chosen,
                                                                strict=True) if c],
                             textposition="bottom right", textfont=dict(color="#555", size=10),
                             marker=dict(color=colour, size=8, symbol="circle",
                                         line=dict(color="white", width=1)),
                             name=label, hovertext=list(hovers[chosen]), hoverinfo="text"))
    vehicles, frames, controls = _moving_vehicles(plan, paths, colours)
    for frame in frames:  # each frame replaces only the vehicles' trace
        frame["traces"] = [len(data)]
    axes = dict(zeroline=False, showgrid=True, gridcolor="#e5e5e5", linecolor="#999",
                mirror=True)
    layout = dict(xaxis=dict(title=dict(text="x, metres east"), **axes),
                  yaxis=dict(title=dict(text="y, metres north"), scaleanchor="x",
                             scaleratio=1, **axes),
                  dragmode="pan", hovermode="closest", plot_bgcolor="white",
                  legend=dict(yanchor="top", y=1.0), margin=dict(l=60, r=20, t=30, b=20),
                  **controls)
    return dict(data=data + vehicles, layout=layout, frames=frames)


def _table(header: tuple[str, ...], rows: list[tuple[object, ...]]) -> str:
    """An HTML table; numbers right-aligned, every text escaped."""
    def cell(value: object) -> str:
        if isinstance(value, float | int) and not isinstance(value, bool):
            return f'<td class="number">{escape(_number(float(value)))}</td>'
        return f"<td>{escape(str(value))}</td>"

    head = "".join(f"<th>{escape(name)}</th>" for name in header)
    body = "".join("<tr>" + "".join(cell(value) for value in row) + "</tr>" for row in rows)
    return f"<table><tr>{head}</tr>{body}</table>"


def _flatten(record: dict | list, prefix: str = "") -> list[tuple[str, object]]:
    """A nested record as (dotted key, value) rows: records in lists by index
    (starts[0].label), lists of plain values on one row, cut short when long."""
    items = record.items() if isinstance(record, dict) else (
        (f"[{i}]", value) for i, value in enumerate(record))
    rows: list[tuple[str, object]] = []
    for key, value in items:
        name = f"{prefix}{key}" if key.startswith("[") or not prefix else f"{prefix}.{key}"
        if isinstance(value, dict) or (isinstance(value, list | tuple)
                                       and any(isinstance(v, dict) for v in value)):
            rows += _flatten(value if isinstance(value, dict) else list(value), name)
        elif isinstance(value, list | tuple):
            shown = ", ".join(_number(v) if isinstance(v, float) else str(v)
                              for v in value[:_LISTED])
            rows.append((name, shown + (f", ... ({len(value)} in all)"
                                        if len(value) > _LISTED else "")))
        else:
            rows.append((name, "" if value is None else value))
    return rows


def _solver_table(record: dict) -> str:
    """The solver's record (plan.json's solver and bound, flattened); a long one folded."""
    rows = _flatten(record)
    table = _table(("setting or statistic", "value"), rows)
    if len(rows) <= _UNFOLDED_ROWS:
        return table
    return f"<details><summary>the solver's record, {len(rows)} rows</summary>{table}</details>"


def _summary(plan: Plan) -> str:
    mission, result = plan.mission, plan.verification
    bound = ("" if plan.gap_bound is None else
             f" (lower bound {_number(plan.lower_bound)} s, within "
             f"{100 * plan.gap_bound:.3g} %)")
    worst = int(np.argmin(result.ratios))
    satisfied = int(result.satisfied.sum())
    place = ("a local frame in metres (not placed on the Earth)" if mission.frame is None else
             f"metres east and north of lat {mission.frame.lat:.7f}°, "
             f"lon {mission.frame.lon:.7f}° (WGS84, azimuthal equidistant)")
    lines = [f'<p class="summary">mission time t<sub>f</sub> = {_number(result.mission_time)} s'
             f"{escape(bound)}; {escape(str(mission.sensor))} sensor, "
             f"{len(result.target_ids)} targets, {len(result.vehicle_ids)} vehicles; "
             f"{satisfied}/{len(result.target_ids)} targets satisfied, the worst "
             f"({escape(result.target_ids[worst])}) collects "
             f"{_number(float(result.ratios[worst]))} &times; its requirement. "
             f"Coordinates: {escape(place)}.</p>"]
    if not result.ok:
        problems = [f"{len(result.target_ids) - satisfied} target(s) short"] + list(
            result.end_errors)
        lines.append(f'<p class="alarm">This plan does NOT verify: '
                     f"{escape('; '.join(problems))}.</p>")
    return "\n".join(lines)


def report_html(plan: Plan) -> str:
    """plan.html's text: a whole page with plotly.js and every style embedded (no network)."""
    result = plan.verification
    served = {tour.vehicle_id: tour.target_ids for tour in plan.tours}
    vehicles = _table(
        ("vehicle", "speed m/s", "bandwidth", "path length m", "time s", "targets served",
         "in visiting order"),
        [(v.id, v.speed, v.bandwidth, float(length), float(t), len(served.get(v.id, ())),
          ", ".join(served.get(v.id, ())) or "none")
         for v, length, t in zip(plan.mission.vehicles, result.path_lengths,
                                 result.path_times, strict=True)])
    solver = {} if plan.solver is None else plan.solver.to_dict()
    record = {"lower_bound_s": plan.lower_bound, "gap_bound": plan.gap_bound,
              **({} if plan.bound is None else {"bound": plan.bound.to_dict()}), **solver}
    import plotly.io

    figure = plotly.io.to_html(
        _figure(plan), validate=False, full_html=False, include_plotlyjs=True, div_id="map",
        auto_play=False,  # the vehicles wait at their starts until asked to fly
        default_height="78vh", config=dict(scrollZoom=True, displaylogo=False, responsive=True))
    title = escape(f"tourplan report: {plan.mission.name}")
    return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
            f"<title>{title}</title><style>{_STYLE}</style></head><body>"
            f"<h1>{title}</h1>{_summary(plan)}"
            "<p>Drag to pan, scroll to zoom, double-click to reset; hover a target for what it "
            "needs and got; move the slider (or press play) to fly the vehicles.</p>"
            f"{figure}<h2>Vehicles</h2>{vehicles}"
            f"<h2>Solver</h2>{_solver_table(record)}"
            "</body></html>\n")
