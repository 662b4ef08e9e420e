"""The report of a study: Pareto front, sensitivities, PNG plots and summary.md.

Plots are drawn with matplotlib's Agg backend. A ``line`` plot averages y over designs
that share x within a group (so a fixed scenario repeated over other variables draws
one line). Sensitivities are Spearman rank correlations of each metric with each
numeric design variable over the designs that gave a finite value.
"""
from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np

from petrel_mj.atomic import write_text
from petrel_mj.studies import metrics as M
from petrel_mj.studies.analyses import ANALYSES
from petrel_mj.studies.formatting import fmt, md_table, pyplot, save_figure
from petrel_mj.studies.spec import Study


def _finite(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def pareto_mask(records: list[dict], objectives) -> list[bool]:
    """Non-dominated designs under ``objectives`` ((column, minimize|maximize), ...), among
    the designs whose objective values are all finite."""
    pts, idx = [], []
    for i, r in enumerate(records):
        vals = [r.get(c) for c, _d in objectives]
        if all(_finite(v) for v in vals):
            pts.append([v if d == "minimize" else -v for v, (_c, d) in zip(vals, objectives)])
            idx.append(i)
    mask = [False] * len(records)
    if not pts:
        return mask
    a = np.array(pts, float)
    for k, p in enumerate(a):
        dominated = np.any(np.all(a <= p, axis=1) & np.any(a < p, axis=1))
        if not dominated:
            mask[idx[k]] = True
    return mask


def _constant(values, rel=1e-9) -> bool:
    """All equal up to rounding noise (a metric the variables do not move)."""
    lo, hi = min(values), max(values)
    return hi - lo <= rel * max(abs(lo), abs(hi), 1e-300)


def sensitivities(study: Study, records: list[dict]) -> dict:
    """{metric: {variable: Spearman rho or nan}}."""
    from scipy.stats import spearmanr

    out = {}
    for m in study.metric_columns:
        row = {}
        for v in study.variables:
            pairs = [(r[v.name], r[m]) for r in records if _finite(r[m]) and _finite(r[v.name])]
            xs = [p[0] for p in pairs]
            ys = [p[1] for p in pairs]
            if len(pairs) < 3 or _constant(xs) or _constant(ys):
                row[v.name] = math.nan
            else:
                row[v.name] = float(spearmanr(xs, ys).statistic)
        out[m] = row
    return out


def _label(study: Study, col: str) -> str:
    unit = study.units.get(col)
    return f"{col} [{unit}]" if unit and unit != "-" else col


def _safe(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_]+", "_", text).strip("_")


def plot_line(study, records, spec, path):
    plt = pyplot()
    x, ys = spec["x"], spec["y"] if isinstance(spec["y"], list) else [spec["y"]]
    group = spec.get("group")
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    groups = sorted({r[group] for r in records}, key=lambda g: (str(type(g)), g)) if group else [None]
    for y in ys:
        for g in groups:
            acc: dict = {}
            for r in records:
                if (group is None or r[group] == g) and _finite(r[x]) and _finite(r[y]):
                    acc.setdefault(r[x], []).append(r[y])
            if not acc:
                continue
            xs = sorted(acc)
            label = y if g is None else (f"{group} = {g:g}" if isinstance(g, float) else f"{group} = {g}")
            if g is not None and len(ys) > 1:
                label = f"{y}, {label}"
            ax.plot(xs, [float(np.mean(acc[k])) for k in xs], marker="o", ms=3, label=label)
    ax.set_xlabel(_label(study, x))
    ax.set_ylabel(_label(study, ys[0]) if len(ys) == 1 else ", ".join(ys))
    if spec.get("logx"):
        ax.set_xscale("log")
    if spec.get("logy"):
        ax.set_yscale("log")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title(spec.get("title", study.name), fontsize=10)
    return save_figure(fig, path)


def plot_scatter(study, records, spec, path, front=None):
    plt = pyplot()
    x, y, c = spec["x"], spec["y"], spec.get("color")
    ok = [r for r in records if _finite(r[x]) and _finite(r[y])]
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    if c and all(_finite(r[c]) for r in ok):
        sc = ax.scatter([r[x] for r in ok], [r[y] for r in ok], c=[r[c] for r in ok], s=14,
                        cmap="viridis")
        fig.colorbar(sc, ax=ax, label=_label(study, c))
    else:
        ax.scatter([r[x] for r in ok], [r[y] for r in ok], s=14, color="0.55", label="designs")
    if front is not None:
        fr = sorted((r for r, m in zip(records, front) if m and _finite(r[x]) and _finite(r[y])),
                    key=lambda r: r[x])
        ax.plot([r[x] for r in fr], [r[y] for r in fr], "o-", color="crimson", ms=5,
                label=f"Pareto front ({len(fr)})")
        ax.legend(fontsize=8)
    ax.set_xlabel(_label(study, x))
    ax.set_ylabel(_label(study, y))
    if spec.get("logx"):
        ax.set_xscale("log")
    if spec.get("logy"):
        ax.set_yscale("log")
    ax.grid(alpha=0.3)
    ax.set_title(spec.get("title", study.name), fontsize=10)
    return save_figure(fig, path)


def plot_pareto(study, records, spec, path):
    x, y = spec["x"], spec["y"]
    directions = dict(study.objectives)
    objectives = ((x, directions.get(x, "minimize")), (y, directions.get(y, "minimize")))
    front = pareto_mask(records, objectives)
    spec = dict(spec)
    spec.setdefault("title", f"{study.name}: {x} ({objectives[0][1]}) vs {y} ({objectives[1][1]})")
    return plot_scatter(study, records, spec, path, front=front)


def plot_sensitivity(study, records, spec, path, sens=None):
    plt = pyplot()
    sens = sens or sensitivities(study, records)
    metrics = spec.get("metrics") or study.metric_columns
    metrics = metrics if isinstance(metrics, list) else [metrics]
    variables = study.variable_names
    a = np.array([[sens[m][v] for v in variables] for m in metrics], float)
    fig, ax = plt.subplots(figsize=(1.6 + 1.3 * len(variables), 1.2 + 0.45 * len(metrics)))
    im = ax.imshow(np.nan_to_num(a), cmap="coolwarm", vmin=-1, vmax=1, aspect="auto")
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            ax.text(j, i, "-" if math.isnan(a[i, j]) else f"{a[i, j]:+.2f}", ha="center",
                    va="center", fontsize=8)
    ax.set_xticks(range(len(variables)), variables, rotation=20, ha="right", fontsize=8)
    ax.set_yticks(range(len(metrics)), metrics, fontsize=8)
    fig.colorbar(im, ax=ax, label="Spearman rank correlation")
    ax.set_title(spec.get("title", f"{study.name}: sensitivities"), fontsize=10)
    return save_figure(fig, path)


PLOTTERS = {"line": plot_line, "scatter": plot_scatter, "pareto": plot_pareto,
            "sensitivity": plot_sensitivity}


def plot_file(spec) -> str:
    if "file" in spec:
        return spec["file"]
    if spec["kind"] == "sensitivity":
        return "sensitivity.png"
    y = spec["y"] if isinstance(spec["y"], list) else [spec["y"]]
    return f"{spec['kind']}_{_safe('_'.join(y))}_vs_{_safe(spec['x'])}.png"


def write_report(study: Study, store, out_dir: Path) -> list[Path]:
    """Plots of the study's report section, its analysis, and summary.md in ``out_dir``."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    records = store.records()
    written = []
    sens = sensitivities(study, records)
    for spec in study.report["plots"]:
        path = out_dir / plot_file(spec)
        if spec["kind"] == "sensitivity":
            written.append(plot_sensitivity(study, records, spec, path, sens))
        else:
            written.append(PLOTTERS[spec["kind"]](study, records, spec, path))
    analysis_md, analysis_files = "", []
    if study.report.get("analysis"):
        analysis_md, analysis_files = ANALYSES[study.report["analysis"]](study, records, out_dir)
        written += analysis_files
    summary = out_dir / "summary.md"
    write_text(summary, summary_markdown(study, records, sens, analysis_md,
                                        [p.name for p in written], store.path.with_suffix(".csv").name))
    return written + [summary]


def power_line(study) -> str:
    """The power model of energy_per_km as summary.md states it: the study's values, and the
    vehicle file's where the study leaves one out (a design variable may change either)."""
    vehicle = study.vehicle_raw.get("power", {})
    parts = []
    for key, value in study.power.items():
        if value is not None:
            parts.append(f"{key} = {value:g}")
        elif key in M.VEHICLE_POWER and M.VEHICLE_POWER[key] in vehicle:
            vkey = M.VEHICLE_POWER[key]
            parts.append(f"{key} = {vehicle[vkey]['value']:g} (the vehicle's power.{vkey})")
        else:
            parts.append(f"{key} not given")
    return ("Power model of energy_per_km: " + ", ".join(parts)
            + " (see petrel_mj.studies.metrics).")


def summary_markdown(study, records, sens, analysis_md, images, csv_name) -> str:
    ok = [r for r in records if r["status"] == "ok"]
    failed = [r for r in records if r["status"] != "ok"]
    try:
        src = str(Path(study.source).resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        src = Path(study.source).name
    s = study.sampler
    sampler = {"grid": "full-factorial grid", "lhs": f"Latin hypercube, seed {s.seed}",
               "sobol": f"scrambled Sobol, seed {s.seed}", "halton": f"scrambled Halton, seed {s.seed}",
               "optuna": f"optuna {s.algorithm}, seed {s.seed}, population {s.population}, "
                         f"batches of {s.batch}"}[s.kind]
    out = [f"# Study `{study.name}`", ""]
    if study.description:
        out += [study.description, ""]
    out += [f"- study file: `{src}`; reproduce with `petrel-mj study {src}`",
            f"- designs: {len(records)} ({len(ok)} ok, {len(failed)} failed), sampler: {sampler}",
            (f"- results: `{csv_name}` (one row per design; floats written so that they read back "
            f"exactly); content hash `{study.hash[:16]}`"), ""]
    if analysis_md:
        out += ["## Findings", "", analysis_md.strip(), ""]
    out += ["## Design variables", ""]
    rows = []
    for v in study.variables:
        dom = (f"[{v.low:g}, {v.high:g}]" + (f", {v.levels} levels" if v.levels else "")
               + (", log" if v.scale == "log" else "")) if v.is_range else ", ".join(map(str, v.choices))
        sets = ", ".join(t.text + (f" x {t.factor:g}" if t.factor != 1.0 else "") for t in v.targets)
        rows.append((f"`{v.name}`", sets, dom))
    out += [md_table(["variable", "sets", "values"], rows), "", "## Scenarios", ""]
    out += [md_table(["scenario", "kind", "settings"],
                     [(f"`{k}`", sc["kind"], "`" + json.dumps(sc["settings"], sort_keys=True) + "`")
                      for k, sc in study.scenarios.items()]), ""]
    if study.power:
        out += [power_line(study), ""]
    out += ["## Metrics", ""]
    rows = []
    for m in study.metrics:
        vals = [r[m.column] for r in records if _finite(r[m.column])]
        rows.append((f"`{m.column}`", f"{m.scenario}.{m.metric}", m.unit,
                     min(vals) if vals else None, float(np.median(vals)) if vals else None,
                     max(vals) if vals else None))
    out += [md_table(["column", "scenario.metric", "unit", "min", "median", "max"], rows), ""]
    if study.objectives:
        mask = pareto_mask(records, study.objectives)
        front = [r for r, f in zip(records, mask) if f]
        front.sort(key=lambda r: r[study.objectives[0][0]])
        obj = ", ".join(f"{c} ({d})" for c, d in study.objectives)
        out += [f"## Pareto front: {obj}", "", f"{len(front)} non-dominated designs"
                + (" (first 15 shown)" if len(front) > 15 else "") + ":", ""]
        cols = study.variable_names + [c for c, _d in study.objectives]
        out += [md_table(["design"] + [f"`{c}`" for c in cols],
                         [[str(r["design_id"])] + [r[c] for c in cols] for r in front[:15]]), ""]
    out += ["## Sensitivities (Spearman rank correlation)", ""]
    out += [md_table(["metric"] + [f"`{v}`" for v in study.variable_names],
                     [[f"`{m}`"] + [sens[m][v] for v in study.variable_names] for m in study.metric_columns]),
            ""]
    if failed:
        reasons: dict = {}
        for r in failed:
            reasons.setdefault(r["error"] or "?", []).append(r["design_id"])
        out += ["## Failed designs", ""]
        for text, ids in list(reasons.items())[:10]:
            out.append(f"- {len(ids)} design(s) (e.g. {ids[0]}): {text}")
        out.append("")
    if images:
        out += ["## Plots", ""] + [f"![{name}]({name})" for name in images] + [""]
    return "\n".join(out)
