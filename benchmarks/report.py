"""results.json (machine-readable), RESULTS.md (tables) and PNG plots, from the measured rows.

A suite run replaces its own entry in results.json and leaves the others; RESULTS.md and the
plots are always regenerated from the whole file, so they never disagree with it.
"""

from __future__ import annotations

import datetime
import json
import os
import platform
import re
import statistics
import subprocess
from importlib import metadata
from pathlib import Path

import numpy as np

__all__ = ["environment", "store_suite", "load_results", "write_markdown", "write_plots",
           "summary"]

HERE = Path(__file__).resolve().parent

TARGETS = {
    "tsp": "mean gap <= 0.3 %, none above 1 % (10 s per instance)",
    "mtsp": "mean gap <= 0.5 %, none above 2 % against LKH-3 (60 s per instance, up to 250 "
            "nodes)",
    "cetsp": "mean gap <= 1 %, none above 3 % (10 s per instance, the 25 of up to 200 disks)",
    "control": "planner t_f <= 1.01 x baseline (median), >= 100x less wall time",
    "scaling": "100,000 targets x 50 vehicles: plan + verify <= 10 min and <= 8 GB; 10,000 x 20 "
               "<= 60 s; 2,000 x 10 <= 15 s",
    "regimes": "median t_f <= 1.01 x the OC polish up to 40 targets, <= 1.02 x the best of many "
               "at 200; spread over seeds <= 2 % in every family",
    "firstrun": "a first run's t_f (empty numba cache) within the warm runs' run-to-run range; "
                "compile time reported",
    "verify": "verify alone grows at most as n^1.2 at fixed density, verdicts those of the "
              "dense integrator",
    "corollary": "t_f / min-max mTSP reference -> 1 as k -> 0 on 5 missions; certified lower "
                 "bound >= 0.9 x t_f for poorly visible targets",
}

TITLES = {
    "tsp": "a. TSP (TSPLIB, nint distances, closed tour)",
    "mtsp": "b. Min-max mTSP (mTSPLib and He & Hao Set I; real-valued, depot = first node)",
    "cetsp": "c. Close-enough TSP (Mennell's sets; best known from Lei & Hao 2024)",
    "control": "d. Planner vs. optimal control (tourplan.baseline)",
    "scaling": "e. Scaling (plan + verify, verify alone)",
    "regimes": "f. Plan quality in every regime (seeded families generated here)",
    "firstrun": "g. First run vs. warm run (compiled kernels outside the time limit)",
    "verify": "h. Verification at scale (near field exact, far field bounded)",
    "corollary": "i. Corollary 1 as a limit (mTSP missions, every k scaled down)",
}


def _cpu() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=HERE.parent,
                              capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def environment() -> dict:
    """Machine, versions and date of a run."""
    versions = {"python": platform.python_version()}
    for package in ("tourplan", "ortools", "numpy", "scipy", "numba", "clarabel", "casadi"):
        try:
            versions[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            pass
    try:
        dirty = bool(subprocess.run(["git", "status", "--porcelain", "--", "tourplan",
                                     "benchmarks/*.py", "pyproject.toml"],
                                    cwd=HERE.parent, capture_output=True, text=True,
                                    check=True).stdout.strip())
    except (OSError, subprocess.CalledProcessError):
        dirty = False
    return {"date": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC"),
            "uncommitted_changes": dirty,
            "machine": f"{_cpu()}, {os.cpu_count()} cores, {platform.system()} "
                       f"{platform.release()}",
            "load_average_at_start": round(os.getloadavg()[0], 2),
            "versions": versions, "commit": _commit()}


def load_results(path: Path) -> dict:
    if path.exists():
        return json.loads(path.read_text())
    return {"suites": {}}


def _clean(value: object) -> object:
    if isinstance(value, float) and not np.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_clean(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def store_suite(path: Path, key: str, rows: list[dict], settings: dict,
                env: dict | None = None) -> dict:
    """Replace one suite's entry in results.json (written atomically); `env` is the
    environment taken when the suite started (the code it ran), by default now."""
    results = load_results(path)
    results["suites"][key] = {"environment": env or environment(), "settings": settings,
                              "rows": rows, "summary": summary(key, rows)}
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(_clean(results), indent=1) + "\n")
    os.replace(tmp, path)
    return results


def summary(key: str, rows: list[dict]) -> dict:
    base = key.split("@")[0]
    out: dict = {"instances": len(rows)}
    if base in ("tsp", "mtsp", "cetsp") and rows:
        gaps = [r["gap_pct"] for r in rows]
        out.update(mean_gap_pct=statistics.fmean(gaps), max_gap_pct=max(gaps),
                   median_gap_pct=statistics.median(gaps))
        lkh3 = [r["gap_pct"] for r in rows if "LKH-3" in r.get("reference_source", "")]
        if base == "mtsp" and lkh3:  # the target is stated against LKH-3's tours
            out.update(lkh3_rows=len(lkh3), lkh3_mean_gap_pct=statistics.fmean(lkh3),
                       lkh3_max_gap_pct=max(lkh3))
        plain = [r["ortools_gap_pct"] for r in rows if r.get("ortools_gap_pct") is not None]
        if plain:
            out.update(ortools_mean_gap_pct=statistics.fmean(plain),
                       ortools_max_gap_pct=max(plain))
        certified = [r["certified_gap_pct"] for r in rows
                     if r.get("certified_gap_pct") is not None]
        if certified:
            out.update(certified_mean_gap_pct=statistics.fmean(certified),
                       certified_max_gap_pct=max(certified))
    if base == "verify" and rows:
        sizes = [r for r in rows if r.get("verify_s") is not None]
        if sizes:
            largest = max(sizes, key=lambda r: r["size"])
            out["highlights"] = (f"{largest['size']:,} targets verified in "
                                 f"{largest['verify_s']:.1f} s (cpu {largest['verify_cpu_s']:.1f} "
                                 f"s), peak {largest['peak_rss_mb']:.0f} MB")
    if base == "firstrun" and rows:
        done = [r for r in rows if "error" not in r]
        out["highlights"] = "; ".join(
            f"{r['instance']}: cold t_f {min(r['cold_tf']):.1f}-{max(r['cold_tf']):.1f}, warm "
            f"{min(r['warm_tf']):.1f}-{max(r['warm_tf']):.1f}, compile "
            f"{max(r['cold_kernels_s']):.0f} s outside the limit" for r in done)
    if base == "scaling":
        orders = []
        for layout in sorted({r.get("layout", "uniform") for r in rows}):
            mine = [r for r in rows if r.get("layout", "uniform") == layout]
            for field, label in (("wall_s", "plan+verify"), ("verify_s", "verify alone")):
                points = [(r["size"], r[field]) for r in mine
                          if r.get(field) and r["size"] >= 2000]
                if len({p[0] for p in points}) >= 2:
                    slope = np.polyfit(np.log([p[0] for p in points]),
                                       np.log([p[1] for p in points]), 1)[0]
                    orders.append(f"{layout} {label} time ~ n^{slope:.2f}")
        if orders:
            out["order"] = "; ".join(orders)
        marks = [f"{r['size']:,} x {r['vehicles']} {r.get('layout', 'uniform')}: "
                 f"{r['wall_s']:.1f} s, {r['peak_rss_mb']:.0f} MB"
                 for r in rows if r.get("wall_s") and (r["size"], r["vehicles"]) in
                 ((2000, 10), (10000, 20), (100000, 50))]
        if marks:
            out["highlights"] = "; ".join(marks)
    if base == "control" and rows:
        ok = [r for r in rows if r.get("tf_ratio") is not None]
        if ok:
            out.update(median_tf_ratio=statistics.median(r["tf_ratio"] for r in ok),
                       median_wall_ratio=statistics.median(r["wall_ratio"] for r in ok))
            polish = [r["polish_gain_pct"] for r in ok if r.get("polish_gain_pct") is not None]
            if polish:
                out["median_polish_gain_pct"] = statistics.median(polish)
    if base == "corollary" and rows:
        out.update(_corollary_summary(rows))
    if base == "regimes" and rows:
        out["families"] = {family: _family_summary([r for r in rows if r["family"] == family])
                           for family in dict.fromkeys(r["family"] for r in rows)}
        out["max_spread"] = max(r["spread"] for r in rows)
        bounded = [r["ratio_to_bound"] for r in rows if r.get("ratio_to_bound")]
        if bounded:
            out["median_ratio_to_bound"] = statistics.median(bounded)
        polished = [f["median_ratio_to_polish"] for f in out["families"].values()
                    if "median_ratio_to_polish" in f]
        if polished:
            out["max_family_median_ratio_to_polish"] = max(polished)
    return out


def _family_summary(rows: list[dict]) -> dict:
    """One regimes family's medians (and its largest spread over seeds)."""
    out = {"missions": len(rows), "median_spread": statistics.median(r["spread"] for r in rows),
           "max_spread": max(r["spread"] for r in rows),
           "median_ratio_to_best": statistics.median(r["ratio_to_best"] for r in rows)}
    for key in ("ratio_to_polish", "ratio_to_bound"):
        values = [r[key] for r in rows if r.get(key)]
        if values:
            out[f"median_{key}"] = statistics.median(values)
    return out


def _corollary_summary(rows: list[dict]) -> dict:
    """Per mission, the rung with the smallest pass radius: t_f / reference and LB / t_f."""
    limits = {}
    for r in rows:
        name = f"{r['instance']} m={r['vehicles']}"
        if name not in limits or r["radius_ratio"] < limits[name]["radius_ratio"]:
            limits[name] = r
    return {"smallest_ratio": {name: {"radius_ratio": r["radius_ratio"],
                                      "ratio_to_reference": r["ratio_to_reference"],
                                      "bound_over_tf": r.get("bound_over_tf")}
                               for name, r in limits.items()},
            "max_limit_ratio_to_reference": max(r["ratio_to_reference"]
                                                for r in limits.values()),
            "min_limit_bound_over_tf": min((r["bound_over_tf"] for r in limits.values()
                                            if r.get("bound_over_tf") is not None),
                                           default=None)}


def _fmt(value: object, digits: int = 2) -> str:
    if value is None:
        return "—"
    if isinstance(value, float):
        if abs(value) >= 1000:
            return f"{value:.1f}"
        return f"{value:.{digits}f}"
    return str(value)


def _table(header: list[str], rows: list[list[object]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(_fmt(c) for c in row) + " |" for row in rows]
    return lines


def _routing_table(key: str, suite: dict, bounds: dict | None = None) -> list[str]:
    """Ours beside the reference; the certified lower bound and gap (ours / bound - 1) where
    the row has one or `bounds` has its (instance, m); plain OR-Tools where it ran."""
    rows = suite["rows"]
    plain = any(r.get("ortools") is not None for r in rows)
    bounds = bounds or {}
    bounded = any(_bound_of(r, bounds) is not None for r in rows)
    header = ["instance", "n", "m", "reference", "tourplan", "gap %"]
    if bounded:
        header += ["lower bound", "certified gap %"]
    header.append("wall s")
    if plain:
        header += ["plain OR-Tools", "gap %", "wall s"]
    body = []
    for r in rows:
        line = [r["instance"], r["size"], r["vehicles"], r["reference"], r["ours"],
                r["gap_pct"]]
        if bounded:
            bound = _bound_of(r, bounds)
            line += [bound, None if bound is None else _certified_gap(r["ours"], bound)]
        line.append(r["wall_s"])
        if plain:
            line += [r.get("ortools"), r.get("ortools_gap_pct"), r.get("ortools_wall_s")]
        body.append(line)
    s = suite["summary"]
    certified = _certified_gaps(rows, bounds)
    for label, field, pick in (("mean", "mean_gap_pct", statistics.fmean),
                               ("max", "max_gap_pct", max)):
        line = [f"**{label}**", "", "", "", "", s.get(field)]
        if bounded:
            line += ["", pick(certified)]
        line.append("")
        if plain:
            line += ["", s.get(f"ortools_{field}"), ""]
        body.append(line)
    if 0 < s.get("lkh3_rows", 0) < s["instances"]:
        for label, field in (("mean", "lkh3_mean_gap_pct"), ("max", "lkh3_max_gap_pct")):
            body.append([f"**{label}, the {s['lkh3_rows']} LKH-3 rows**", "", "", "", "",
                         s[field]] + ["", ""] * bounded + [""] + ["", "", ""] * plain)
    return _table(header, body)


def _bound_of(row: dict, bounds: dict) -> float | None:
    """The row's own lower bound (tsp, cetsp), else the one `bounds` has for it (mtsp)."""
    if row.get("lower_bound") is not None:
        return row["lower_bound"]
    found = bounds.get((row["instance"], row["vehicles"]))
    return None if found is None else found["lower_bound"]


def _certified_gap(value: float, bound: float) -> float:
    return 100.0 * (value / bound - 1.0)


def _certified_gaps(rows: list[dict], bounds: dict) -> list[float]:
    """ours / lower bound - 1 (in %) of the rows that have a bound."""
    return [_certified_gap(r["ours"], b) for r in rows
            if (b := _bound_of(r, bounds)) is not None]


def _mtsp_bounds(suites: dict) -> dict:
    """The `mtspbound` rows by (instance, m), with the bound's commit and settings."""
    stored = suites.get("mtspbound")
    return {} if stored is None else {(r["instance"], r["vehicles"]): r
                                      for r in stored["rows"]}


def _header(suite: dict) -> list[str]:
    env = suite["environment"]
    versions = ", ".join(f"{k} {v}" for k, v in env["versions"].items())
    settings = "; ".join(f"{k}: {v}" for k, v in suite["settings"].items())
    load = (f", load average {env['load_average_at_start']} at the start"
            if "load_average_at_start" in env else "")
    dirty = " (with uncommitted code changes)" if env.get("uncommitted_changes") is True else ""
    return [f"*Measured {env['date']} at commit {env['commit']}{dirty} on {env['machine']}"
            f"{load}.*  ",
            f"*Versions: {versions}.*  ", f"*Settings: {settings}.*", ""]


def write_markdown(results: dict, path: Path, notes: dict[str, str] | None = None) -> None:
    """RESULTS.md: one section per suite (and before/after where a `suite@label` exists)."""
    notes = notes or {}
    suites = results["suites"]
    lines = ["# tourplan benchmarks", "",
             "Generated by `python -m benchmarks` (`make bench`) from `benchmarks/results.json`; "
             "every number below is what that run measured. Instances and best-known values are "
             "read at run time from `../shared/bench` (see its README for sources and "
             "conventions). Gaps are (ours - reference) / reference.", ""]
    if "intro" in notes:
        lines += [notes["intro"], ""]
    bounds = _mtsp_bounds(suites)
    summary_rows = []
    for key in TITLES:
        if key in suites:
            summary_rows.append([TITLES[key].split(" (")[0], TARGETS[key],
                                 _summary_text(key, suites[key], bounds)])
            for other in _own_runs(key, suites):
                summary_rows.append([f"{TITLES[key].split(' (')[0]}, `{other}`", "—",
                                     _summary_text(key, suites[other], bounds)])
    if summary_rows:
        lines += ["## Summary", ""] + _table(["suite", "target", "measured"], summary_rows)
        lines.append("")
    for key, title in TITLES.items():
        if key not in suites:
            continue
        suite = suites[key]
        lines += [f"## {title}", "", f"Target: {TARGETS[key]}.", ""]
        lines += _header(suite)
        if key in notes:
            lines += [notes[key], ""]
        if key in ("tsp", "mtsp", "cetsp"):
            lines += _routing_table(key, suite, bounds if key == "mtsp" else None)
            lines += ["", f"![gaps]({key}_gaps.png)", ""]
            if key == "mtsp" and "mtspbound" in suites:
                lines += _bound_note(suites["mtspbound"])
        elif key == "control":
            lines += _control_table(suite) + [""]
        elif key == "scaling":
            lines += _scaling_table(suite) + ["", "![scaling](scaling.png)", ""]
        elif key == "regimes":
            lines += _regimes_table(suite) + [""]
        elif key == "firstrun":
            lines += _first_run_table(suite) + [""]
        elif key == "verify":
            lines += _verify_table(suite, suites.get("verify_dense")) + [""]
        elif key == "corollary":
            lines += _corollary_table(suite) + [""]
        own = _own_runs(key, suites)
        for other in sorted(k for k in suites if k.startswith(key + "@")):
            if other in own:
                lines += _labelled_run(key, other, suites, notes,
                                       bounds if key == "mtsp" else None)
            else:
                lines += _before_after(key, other, suites)
    # Sections that other tools keep in the same file, between <!-- name:start/end --> marks.
    kept = _foreign_blocks(path.read_text()) if path.exists() else []
    path.write_text("\n".join(lines) + "\n" + "".join(f"\n{block}\n" for block in kept))


def _bound_note(stored: dict) -> list[str]:
    env = stored["environment"]
    settings = "; ".join(f"{k}: {v}" for k, v in stored["settings"].items())
    return [f"*Lower bounds: `python -m benchmarks mtspbound` at commit {env['commit']}, "
            f"{env['date']} ({settings}); a deterministic function of the instance and m, "
            "joined to the rows by (instance, m).*", ""]


def _own_runs(key: str, suites: dict) -> list[str]:
    """The `key@label` runs of a routing suite on instances the `key` run does not have (such
    as CETSP's 492-1,000 disks, or mtsp's 318-1,173 nodes): each gets a table of its own, not
    a before/after one."""
    if key not in ("tsp", "mtsp", "cetsp") or key not in suites:
        return []
    main = {(r["instance"], r["vehicles"]) for r in suites[key]["rows"]}
    return sorted(other for other in suites if other.startswith(key + "@")
                  and not main & {(r["instance"], r["vehicles"]) for r in suites[other]["rows"]})


def _labelled_run(key: str, other: str, suites: dict, notes: dict[str, str],
                  bounds: dict | None) -> list[str]:
    """A labelled run on other instances than the suite's own (e.g. larger ones): its own
    table, header and notes (`## suite@label` in notes.md)."""
    stored = suites[other]
    label = other.split("@", 1)[1]
    limit = stored["settings"].get("time_limit_s")
    count = stored["summary"]["instances"]
    out = [f"### `{label}`: {count} more {'row' if count == 1 else 'rows'}"
           + (f" at {limit:g} s" if limit is not None else ""), ""]
    out += _header(stored)
    if other in notes:
        out += [notes[other], ""]
    return out + _routing_table(key, stored, bounds) + [""]


def _foreign_blocks(text: str) -> list[str]:
    return [m.group(0) for m in re.finditer(r"<!-- ([\w.-]+):start -->.*?<!-- \1:end -->", text,
                                            flags=re.DOTALL)]


def _summary_text(key: str, stored: dict, bounds: dict) -> str:
    s = stored["summary"]
    if key in ("tsp", "mtsp", "cetsp"):
        text = (f"mean {_fmt(s.get('mean_gap_pct'))} %, max {_fmt(s.get('max_gap_pct'))} % "
                f"over {s['instances']}")
        if s.get("ortools_mean_gap_pct") is not None:
            text += (f" (plain OR-Tools: mean {_fmt(s['ortools_mean_gap_pct'])} %, max "
                     f"{_fmt(s['ortools_max_gap_pct'])} %)")
        if s.get("lkh3_rows"):
            text += (f"; against LKH-3 ({s['lkh3_rows']} rows): mean "
                     f"{_fmt(s['lkh3_mean_gap_pct'])} %, max {_fmt(s['lkh3_max_gap_pct'])} %")
        certified = _certified_gaps(stored["rows"], bounds if key == "mtsp" else {})
        if certified:
            text += (f"; certified gap (ours / lower bound - 1): mean "
                     f"{_fmt(statistics.fmean(certified))} %, max {_fmt(max(certified))} %")
        return text
    if key == "control":
        return (f"median t_f ratio {_fmt(s.get('median_tf_ratio'), 4)}, median wall ratio "
                f"{_fmt(s.get('median_wall_ratio'), 4)} over {s['instances']}")
    if key == "regimes":
        return (f"max spread over seeds {_fmt(s.get('max_spread'), 4)} (max/min t_f), largest "
                f"family median t_f / OC polish "
                f"{_fmt(s.get('max_family_median_ratio_to_polish'), 4)}, median t_f / lower "
                f"bound {_fmt(s.get('median_ratio_to_bound'), 3)}, over {s['instances']} "
                "missions")
    if key == "corollary":
        limits = s.get("smallest_ratio", {})
        lowest = min(r["ratio_to_reference"] for r in limits.values())
        return (f"at the smallest k, t_f / reference {_fmt(lowest, 4)}-"
                f"{_fmt(s.get('max_limit_ratio_to_reference'), 4)}, "
                f"LB / t_f >= {_fmt(s.get('min_limit_bound_over_tf'), 3)}, over {len(limits)} "
                "missions")
    return f"{s['instances']} runs; {s.get('highlights', 'see the section')}"


def _before_after(key: str, other: str, suites: dict) -> list[str]:
    label = other.split("@", 1)[1]
    before = {(r["instance"], r["vehicles"]): r for r in suites[other]["rows"]}
    rows = []
    for r in suites[key]["rows"]:
        b = before.get((r["instance"], r["vehicles"]))
        if b is not None:
            rows.append([r["instance"], r["vehicles"], b["ours"], b["gap_pct"], r["ours"],
                         r["gap_pct"]])
    if not rows:
        return []
    env = suites[other]["environment"]
    settings = "; ".join(f"{k}: {v}" for k, v in suites[other]["settings"].items())
    out = [f"### Before/after: `{label}` vs. now", "",
           f"*`{label}` measured {env['date']} (settings: {settings}).*", ""]
    out += _table(["instance", "m", f"{label}", "gap %", "now", "gap %"], rows)
    return out + [""]


def _control_table(suite: dict) -> list[str]:
    header = ["mission", "targets", "vehicles", "sensor", "planner t_f", "planner s",
              "baseline t_f", "baseline s", "t_f ratio", "wall ratio", "polished t_f",
              "polish gain %"]
    body = [[r["instance"], r["size"], r["vehicles"], r["sensor"], r["planner_tf"],
             r["planner_wall_s"], r.get("baseline_tf"), r.get("baseline_wall_s"),
             r.get("tf_ratio"), r.get("wall_ratio"), r.get("polished_tf"),
             r.get("polish_gain_pct")] for r in suite["rows"]]
    s = suite["summary"]
    body.append(["**median**", "", "", "", "", "", "", "", s.get("median_tf_ratio"),
                 s.get("median_wall_ratio"), "", s.get("median_polish_gain_pct")])
    return _table(header, body)


def _verify_table(suite: dict, dense: dict | None) -> list[str]:
    """Sparse verification per size (and the dense integrator's time where it was run)."""
    dense_s = {(r["family"], r["size"]): r["verify_s"] for r in (dense or {}).get("rows", [])
               if r.get("method") == "dense" and r.get("verify_s") is not None}
    header = ["family", "targets", "vehicles", "segments", "verify s", "cpu s", "peak RSS MB",
              "max far bound / required", "dense verify s"]
    body = [[r["family"], r["size"], r["vehicles"], r.get("segments"), r.get("verify_s"),
             r.get("verify_cpu_s"), r.get("peak_rss_mb"), r.get("far_bound_relative_max"),
             dense_s.get((r["family"], r["size"]))] for r in suite["rows"]]
    lines = _table(header, body)
    exponents = suite["settings"].get("growth_exponents", {})
    if exponents:
        lines += ["", "Fitted growth (log-log, time against targets): " + "; ".join(
            f"{name} n^{value:.2f}" for name, value in exponents.items()) + "."]
    if dense:
        env = dense["environment"]
        lines += ["", f"*Dense integrator measured at {env.get('commit')} on {env['date']} "
                  f"(load average {env.get('load_average_at_start')}).*"]
    return lines


def _first_run_table(suite: dict) -> list[str]:
    header = ["mission", "limit s", "cold t_f", "warm t_f", "compile s (cold)",
              "load s (warm)", "cold median within warm range", "all verified"]
    body = [[r["instance"], r.get("time_limit"), " / ".join(f"{t:.1f}" for t in r["cold_tf"]),
             " / ".join(f"{t:.1f}" for t in r["warm_tf"]),
             " / ".join(f"{t:.1f}" for t in r["cold_kernels_s"]),
             " / ".join(f"{t:.1f}" for t in r["warm_kernels_s"]),
             r["cold_within_warm_range"], r["all_verified"]]
            for r in suite["rows"] if "error" not in r]
    return _table(header, body)


def _regimes_table(suite: dict) -> list[str]:
    header = ["mission", "targets", "vehicles", "sensor", "t_f", "spread", "best long",
              "/ best", "lower bound", "/ bound", "OC polish", "/ polish", "before", "wall s"]
    body = [[r["instance"], r["size"], r["vehicles"], r["sensor"], r["tf"], _fmt(r["spread"], 4),
             r["best_long"], _fmt(r["ratio_to_best"], 4), r.get("lower_bound"),
             _fmt(r.get("ratio_to_bound"), 4), r.get("polished_tf"),
             _fmt(r.get("ratio_to_polish"), 4), r.get("before_tf"), r["wall_s"]]
            for r in suite["rows"]]
    families = summary("regimes", suite["rows"]).get("families", {})
    per_family = [[family, f["missions"], *(_fmt(f.get(key), 4) for key in (
        "median_spread", "max_spread", "median_ratio_to_best", "median_ratio_to_polish",
        "median_ratio_to_bound"))] for family, f in families.items()]
    return _table(header, body) + ["", "Per family (medians over its missions):", ""] + _table(
        ["family", "missions", "median spread", "max spread", "median / best",
         "median / polish", "median / bound"], per_family)


def _corollary_table(suite: dict) -> list[str]:
    header = ["mission", "targets", "m", "pass radius / spacing", "k", "t_f", "mTSP reference",
              "t_f / reference", "lower bound", "LB / t_f", "bound block", "wall s"]
    body = [[r["instance"], r["size"], r["vehicles"], f"{r['radius_ratio']:g}",
             f"{r['k']:.4g}", r["tf"], r["reference"], f"{r['ratio_to_reference']:.4f}",
             r.get("lower_bound"), None if r.get("bound_over_tf") is None
             else f"{r['bound_over_tf']:.4f}", r.get("bound_block"), r["wall_s"]]
            for r in suite["rows"]]
    return _table(header, body)


def _scaling_table(suite: dict) -> list[str]:
    header = ["targets", "vehicles", "layout", "plan+verify s", "peak RSS MB", "verify s",
              "verify peak MB", "t_f", "status"]
    body = [[r["size"], r["vehicles"], r.get("layout", "uniform"), r.get("wall_s"),
             r.get("peak_rss_mb"), r.get("verify_s"), r.get("verify_peak_mb"),
             r.get("mission_time"), r["status"]] for r in suite["rows"]]
    lines = _table(header, body)
    order = suite["summary"].get("order")
    if order:
        lines += ["", "Fitted growth (log-log slope over sizes >= 2,000, the vehicles growing "
                  f"with the targets): {order}."]
    return lines


def write_plots(results: dict, folder: Path) -> None:
    """Gap per instance (ours vs. plain OR-Tools) and time vs. size."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    suites = results["suites"]
    for key in ("tsp", "mtsp", "cetsp"):
        if key not in suites:
            continue
        rows = suites[key]["rows"]
        labels = [r["instance"] + (f" m{r['vehicles']}" if key == "mtsp" else "")
                  for r in rows]
        x = np.arange(len(rows))
        fig, ax = plt.subplots(figsize=(max(6, 0.35 * len(rows)), 4))
        ax.bar(x - 0.2, [r["gap_pct"] for r in rows], 0.4, label="tourplan")
        if any(r.get("ortools_gap_pct") is not None for r in rows):
            ax.bar(x + 0.2, [r.get("ortools_gap_pct") or 0.0 for r in rows], 0.4,
                   label="plain OR-Tools")
        ax.set_xticks(x, labels, rotation=90, fontsize=7)
        ax.set_ylabel("gap to reference (%)")
        ax.set_title(TITLES[key].split(" (")[0] + ": gap per instance", fontsize=10)
        ax.axhline(0, color="black", linewidth=0.5)
        ax.legend()
        fig.tight_layout()
        fig.savefig(folder / f"{key}_gaps.png", dpi=110)
        plt.close(fig)
    if "scaling" in suites:
        rows = [r for r in suites["scaling"]["rows"] if r.get("wall_s") is not None]
        if rows:
            fig, ax = plt.subplots(figsize=(6, 4))
            for m in sorted({r["vehicles"] for r in rows}):
                sub = sorted((r for r in rows if r["vehicles"] == m), key=lambda r: r["size"])
                ax.loglog([r["size"] for r in sub], [r["wall_s"] for r in sub], "o-",
                          label=f"plan+verify, {m} vehicles")
            sub = sorted((r for r in rows if r.get("verify_s")), key=lambda r: r["size"])
            ax.loglog([r["size"] for r in sub], [r["verify_s"] for r in sub], "kx",
                      label="verify alone")
            ax.set_xlabel("targets")
            ax.set_ylabel("wall time (s)")
            ax.legend(fontsize=7)
            fig.tight_layout()
            fig.savefig(folder / "scaling.png", dpi=110)
            plt.close(fig)
