"""The shipped study of range per unit of energy against the current (studies/transit_energy.yaml).

The study file loads (its design, its head and cross currents, every metric available
from the transit task); a tiny copy of it (glide and thrust, still water and a 0.5 m/s
head current, a 100 m route) runs through the study runner to finite metrics in the
physical order: in still water the glide goes farther per kJ than the propeller, and a
head current faster than the glide takes its range per kJ below the still-water one
(below zero: it is carried back) while the propeller still arrives; the findings are
written. The shipped CSV holds every design of the file with every metric, made by the
file as it stands (its content hash), and in the same physical order.
"""
from __future__ import annotations

import csv
import math
import re
from pathlib import Path

import yaml

from petrel_mj.studies import metrics as M
from petrel_mj.studies.runner import run_study
from petrel_mj.studies.samplers import design_count
from petrel_mj.studies.spec import load_study

ROOT = Path(__file__).resolve().parent.parent
FILE = ROOT / "studies" / "transit_energy.yaml"
RESULTS = ROOT / "studies" / "transit_energy"
SPEEDS = (0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.5)  # m/s, besides still water
MODES = ("glide", "thrust", "hybrid")
METRICS = ("range_per_energy", "route_progress", "energy_used", "reached", "mission_time",
           "propeller_time", "surfacings", "max_cross_track")


def _scenarios() -> dict:
    """scenario -> current (xi, eta, zeta) of the study's design."""
    out = {"still": (0.0, 0.0, 0.0)}
    for u in SPEEDS:
        out[f"head_{round(100 * u):03d}"] = (-u, 0.0, 0.0)  # against the route along +x
        out[f"cross_{round(100 * u):03d}"] = (0.0, 0.0, u)  # plan view -y, across it
    return out


def _finite(x) -> bool:
    return isinstance(x, float) and math.isfinite(x)


def test_the_study_file_loads_with_its_design():
    study = load_study(FILE)
    assert study.name == FILE.stem and design_count(study) == len(MODES)
    (mode,) = study.variables
    assert mode.name == "mode" and mode.choices == MODES
    assert {t.text for t in mode.targets} == {f"scenarios.{n}.options.mode" for n in _scenarios()}
    assert set(study.scenarios) == set(_scenarios())
    for name, current in _scenarios().items():
        settings = study.scenarios[name]["settings"]
        assert settings["name"] == "transit" and settings["seed"] == 0
        assert settings["options"]["waypoints"] == [[400.0, 0.0]]
        assert tuple(settings["options"]["current"]) == current
    assert set(study.metric_columns) == {f"{n}.{m}" for n in _scenarios() for m in METRICS}
    for m in study.metrics:
        assert M.metric_available(m.metric, "task", "transit")
    assert study.units["still.range_per_energy"] == "m/kJ" and study.units["still.energy_used"] == "kJ"


def _tiny(tmp_path) -> Path:
    """The study file cut down: glide and thrust, still water and a 0.5 m/s head current,
    a 100 m route, its 500 s time limit."""
    data = yaml.safe_load(FILE.read_text(encoding="utf-8"))
    keep = ("still", "head_050")
    data["name"] = "transit_tiny"
    data["design"]["mode"] = {"set": [f"scenarios.{n}.options.mode" for n in keep],
                              "values": ["glide", "thrust"]}
    data["scenarios"] = {n: data["scenarios"][n] for n in keep}
    for scenario in data["scenarios"].values():
        scenario["options"]["waypoints"] = [[100.0, 0.0]]
        scenario["seconds"] = 500.0
    data["metrics"] = [c for c in data["metrics"] if c.split(".")[0] in keep]
    path = tmp_path / "transit_tiny.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return path


def test_a_tiny_copy_runs_to_finite_metrics_in_physical_order(tmp_path):
    out = tmp_path / "out"
    summary = run_study(_tiny(tmp_path), backend="serial", output=out, progress=False,
                        log=lambda _text: None)
    assert summary["designs"] == 2 and summary["failed"] == 0
    with open(summary["csv"], newline="", encoding="utf-8") as fh:
        rows = {r["mode"]: r for r in csv.DictReader(fh)}
    values = {mode: {k: float(v) for k, v in r.items() if "." in k} for mode, r in rows.items()}
    for mode, metrics in values.items():
        assert len(metrics) == 2 * len(METRICS), mode
        assert all(_finite(x) for x in metrics.values()), (mode, metrics)
        for scen in ("still", "head_050"):
            energy, progress = metrics[f"{scen}.energy_used"], metrics[f"{scen}.route_progress"]
            assert energy > 0 and math.isclose(metrics[f"{scen}.range_per_energy"], progress / energy,
                                               rel_tol=1e-9)
    glide, thrust = values["glide"], values["thrust"]
    assert glide["still.range_per_energy"] > thrust["still.range_per_energy"] > 0
    assert glide["head_050.range_per_energy"] < 0 < glide["still.range_per_energy"]  # carried back
    assert thrust["head_050.reached"] == thrust["still.reached"] == 1.0
    assert glide["still.propeller_time"] == 0 and thrust["still.propeller_time"] > 0
    text = (out / "summary.md").read_text(encoding="utf-8")
    assert "## Findings" in text and "Thrust beats glide per kJ" in text
    assert (out / "range_per_energy_vs_current.png").is_file()


def test_the_shipped_results_hold_every_design_and_metric_of_the_file():
    study = load_study(FILE)
    with open(RESULTS / f"{study.name}.csv", newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert [int(r["design_id"]) for r in rows] == list(range(design_count(study)))
    assert [r["mode"] for r in rows] == list(MODES)
    assert all(r["status"] == "ok" and not r["error"] for r in rows)
    for r in rows:
        for column in study.metric_columns:
            assert _finite(float(r[column])), (r["mode"], column)
    summary = (RESULTS / "summary.md").read_text(encoding="utf-8")
    assert f"content hash `{study.hash[:16]}`" in summary  # made by the file as it stands
    assert re.search(r"## Findings\s+\*\*In short", summary)
    by = {r["mode"]: {c: float(r[c]) for c in study.metric_columns} for r in rows}
    glide, thrust, hybrid = by["glide"], by["thrust"], by["hybrid"]
    assert glide["still.range_per_energy"] > thrust["still.range_per_energy"]
    assert glide["head_050.range_per_energy"] < glide["still.range_per_energy"]
    assert all(thrust[f"{n}.reached"] == 1.0 for n in _scenarios())
    assert all(glide[f"{n}.propeller_time"] == 0.0 for n in _scenarios())
    for n in _scenarios():  # the hybrid never does worse than the worse of the two
        assert hybrid[f"{n}.range_per_energy"] >= min(glide[f"{n}.range_per_energy"],
                                                      thrust[f"{n}.range_per_energy"]) - 1e-9, n
