"""The command line: petrel_mj.cli.main in-process, and the installed console script once."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from petrel_mj import cli
from petrel_mj import load
from petrel_mj.analysis import experiments
from petrel_mj.analysis.equilibrium import eq11_speed
from petrel_mj.errors import SimulationDiverged

HEADER = "t,xi,eta,zeta,phi,theta,psi,u,v,w,p,q,r"
HELIX = "dB=7,dlp=0.1,delta_v=0.7"


def _simulate(out, *extra, controls=HELIX, duration="20"):
    return cli.main(["simulate", "--controls", controls, "--duration", duration,
                     "--output", str(out), *extra])


def _read_csv(path):
    with open(path) as handle:
        header = handle.readline().rstrip("\n")
    return header, np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


def _temporaries(directory):
    return sorted(p.name for p in Path(directory).iterdir() if p.name.endswith(".tmp"))


def _one_error_line(capsys):
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("petrel-mj: error:"), err
    return lines[0]


@pytest.fixture(scope="module")
def helix_run(tmp_path_factory):
    """The 20 s helix-rudder start written by `simulate` (default dt, sample, u0)."""
    out = tmp_path_factory.mktemp("sim") / "X.csv"
    assert _simulate(out) == 0
    return out


# --------------------------------------------------------------------------- simulate


def test_simulate_header(helix_run):
    header, _rows = _read_csv(helix_run)
    assert header == HEADER


def test_simulate_rows_and_times(helix_run):
    _header, rows = _read_csv(helix_run)
    assert rows.shape == (21, 13)
    np.testing.assert_allclose(rows[:, 0], np.arange(21.0), atol=1e-9)


def test_simulate_first_row_is_the_initial_state(helix_run):
    _header, rows = _read_csv(helix_run)
    expected = np.zeros(13)
    expected[7] = 0.001  # u0, the default --u0
    np.testing.assert_allclose(rows[0], expected, rtol=0, atol=1e-12)


def test_simulate_moves_the_vehicle(helix_run):
    """The controls reach the model: dB = +7 N makes the glider rise and the rudder turns it."""
    _header, rows = _read_csv(helix_run)
    last = rows[-1]
    assert last[2] > 0.5  # eta, m (up)
    assert last[7] > 0.01  # u, m/s
    assert abs(last[6]) > 0.05  # psi, rad


def test_simulate_u0(tmp_path):
    out = tmp_path / "u0.csv"
    assert _simulate(out, "--u0", "0.05", duration="2") == 0
    _header, rows = _read_csv(out)
    assert rows[0, 7] == pytest.approx(0.05, abs=1e-12)


def test_simulate_sample(tmp_path):
    out = tmp_path / "s2.csv"
    assert _simulate(out, "--sample", "2") == 0
    _header, rows = _read_csv(out)
    assert rows.shape[0] == 11
    np.testing.assert_allclose(rows[:, 0], np.arange(0.0, 21.0, 2.0), atol=1e-9)


def test_simulate_reference_engine_matches_mujoco(tmp_path, monkeypatch):
    engines = []
    real = experiments.simulate

    def spy(*args, **kwargs):
        engines.append(kwargs["engine"])
        return real(*args, **kwargs)

    monkeypatch.setattr(experiments, "simulate", spy)
    ours, ref = tmp_path / "mujoco.csv", tmp_path / "reference.csv"
    assert _simulate(ours, "--dt", "0.02", duration="10") == 0  # a transient from rest
    assert _simulate(ref, "--engine", "reference", duration="10") == 0
    assert engines == ["mujoco", "reference"]
    header, a = _read_csv(ours)
    header_ref, b = _read_csv(ref)
    assert header_ref == header == HEADER
    assert a.shape == b.shape == (11, 13)
    assert b[-1, 0] == pytest.approx(10.0)
    assert b[-1, 7] > 0.01  # the reference run moved too, so the comparison means something
    assert not np.array_equal(a, b)  # two different integrators, not one run twice
    assert a[-1, 7] == pytest.approx(b[-1, 7], rel=1e-3)


# --------------------------------------------------------------------------- bad input


@pytest.mark.parametrize("controls,culprits", [
    ("dX=1", ["'dX'"]),
    ("dB=9", ["'dB'", "[-7, 7]"]),
    ("dB=nan", ["'dB'", "not finite"]),
    ("dB", ["'dB'", "NAME=VALUE"]),
    ("dB=7,dB=6", ["'dB'", "twice"]),
    ("dB=seven", ["dB=seven", "not a number"]),
])
def test_simulate_bad_controls(tmp_path, capsys, controls, culprits):
    out = tmp_path / "out.csv"
    assert _simulate(out, controls=controls, duration="2") == 2
    line = _one_error_line(capsys)
    for culprit in culprits:
        assert culprit in line, line
    assert not out.exists()
    assert _temporaries(tmp_path) == []


def test_simulate_unreadable_vehicle(tmp_path, capsys):
    out = tmp_path / "out.csv"
    assert _simulate(out, "--vehicle", "/nonexistent.yaml", duration="2") == 2
    line = _one_error_line(capsys)
    assert "/nonexistent.yaml" in line
    assert not out.exists()


def test_simulate_invalid_vehicle(tmp_path, capsys):
    vehicle = tmp_path / "bad.yaml"
    vehicle.write_text("name: petrel\n")  # valid YAML, every section missing
    assert _simulate(tmp_path / "out.csv", "--vehicle", str(vehicle), duration="2") == 2
    line = _one_error_line(capsys)
    assert str(vehicle) in line and "missing section" in line


def test_simulate_output_directory_missing(tmp_path, capsys):
    out = tmp_path / "no_such_dir" / "out.csv"
    assert _simulate(out, duration="2") == 2
    line = _one_error_line(capsys)
    assert str(out) in line
    assert not out.parent.exists()


def test_simulate_output_is_a_directory(tmp_path, capsys):
    assert _simulate(tmp_path, duration="2") == 2
    assert str(tmp_path) in _one_error_line(capsys)


def test_simulate_sample_not_a_multiple_of_dt(tmp_path, capsys):
    out = tmp_path / "out.csv"
    assert _simulate(out, "--dt", "0.02", "--sample", "0.07", duration="2") == 2
    line = _one_error_line(capsys)
    assert "--sample" in line and "0.07" in line and "--dt" in line
    assert not out.exists()
    assert _temporaries(tmp_path) == []


# --------------------------------------------------------------------------- atomic output


GOOD = "a good file from an earlier run\n"


def test_failed_simulate_keeps_the_old_file(tmp_path, capsys):
    out = tmp_path / "X.csv"
    out.write_text(GOOD)
    assert _simulate(out, controls="dB=9", duration="2") == 2
    _one_error_line(capsys)
    assert out.read_text() == GOOD
    assert _temporaries(tmp_path) == []


def test_simulate_failing_mid_run_keeps_the_old_file(tmp_path, capsys, monkeypatch):
    out = tmp_path / "X.csv"
    out.write_text(GOOD)
    seen = {}

    def diverge(*args, **kwargs):
        seen["temporaries"] = _temporaries(tmp_path)  # the temporary exists during the run
        kwargs["progress"](1.0)
        raise SimulationDiverged("simulation diverged after t = 1.0000 s: test")

    monkeypatch.setattr(experiments, "simulate", diverge)
    assert _simulate(out, duration="2") == 2
    assert "diverged" in _one_error_line(capsys)
    assert len(seen["temporaries"]) == 1 and seen["temporaries"][0].startswith(".X.csv.")
    assert out.read_text() == GOOD
    assert _temporaries(tmp_path) == []


def test_interrupted_simulate_keeps_the_old_file(tmp_path, capsys, monkeypatch):
    out = tmp_path / "X.csv"
    out.write_text(GOOD)

    def interrupt(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(experiments, "simulate", interrupt)
    assert _simulate(out, duration="2") == 130
    assert "interrupted" in capsys.readouterr().err
    assert out.read_text() == GOOD
    assert _temporaries(tmp_path) == []


def test_successful_simulate_replaces_the_old_file(tmp_path):
    out = tmp_path / "X.csv"
    out.write_text(GOOD)
    assert _simulate(out, duration="2") == 0
    header, rows = _read_csv(out)
    assert header == HEADER and rows.shape == (3, 13)
    assert _temporaries(tmp_path) == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["X.csv"]


def test_output_file_mode_follows_umask(tmp_path):
    out = tmp_path / "X.csv"
    old = os.umask(0o022)
    try:
        assert _simulate(out, duration="1") == 0
    finally:
        os.umask(old)
    assert out.stat().st_mode & 0o777 == 0o644


def test_simulate_vehicle_not_yaml_is_one_line(tmp_path, capsys):
    vehicle = tmp_path / "broken.yaml"
    vehicle.write_text("name: [petrel\n")
    assert _simulate(tmp_path / "out.csv", "--vehicle", str(vehicle), duration="1") == 2
    assert str(vehicle) in _one_error_line(capsys)


# --------------------------------------------------------------------------- experiment


def test_experiment_helix_rudder_json(capsys):
    assert cli.main(["experiment", "helix-rudder", "--json"]) == 0
    out = capsys.readouterr().out
    data = json.loads(out)  # the whole of stdout is one JSON object
    assert isinstance(data, dict)
    for key in ("diameter_m", "period_s", "rise_per_turn_m", "u", "v", "w", "q", "alpha",
                "beta"):
        assert isinstance(data[key], float) and np.isfinite(data[key]), key
    paper = data["paper"]
    assert paper["period_s"] == 272  # 2 x the paper's half turn of 136 s
    assert paper["rise_per_turn_m"] == pytest.approx(33.6)  # 2 x 16.8 m
    assert paper["diameter_m"] == 12.5
    # a steady helix: turns in under 10 minutes, rises, and a plausible diameter
    assert 0 < data["period_s"] < 600
    assert data["rise_per_turn_m"] > 0
    assert 1 < data["diameter_m"] < 100


def test_experiment_thrust_text(capsys):
    assert cli.main(["experiment", "thrust-800rpm"]) == 0
    out = capsys.readouterr().out
    assert "speed" in out
    line = next(l for l in out.splitlines() if l.startswith("speed"))
    _name, paper, simulated, *_ = line.split()
    expected = eq11_speed(load(), 800.0 / 60.0)
    assert float(paper) == pytest.approx(expected, rel=1e-3)
    assert float(simulated) == pytest.approx(expected, rel=0.02)


def test_experiment_unreadable_vehicle(capsys):
    assert cli.main(["experiment", "thrust-800rpm", "--vehicle", "/nonexistent.yaml"]) == 2
    assert "/nonexistent.yaml" in _one_error_line(capsys)


# --------------------------------------------------------------------------- console script


def _console_script():
    here = Path(sys.executable).parent / "petrel-mj"
    return str(here) if here.exists() else shutil.which("petrel-mj")


def test_console_script(tmp_path):
    script = _console_script()
    assert script, "the petrel-mj entry point is not installed"
    out = tmp_path / "X.csv"
    done = subprocess.run([script, "simulate", "--controls", HELIX, "--duration", "3",
                           "--output", str(out)], capture_output=True, text=True, timeout=600,
                          cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    header, rows = _read_csv(out)
    assert header == HEADER and rows.shape == (4, 13)
    bad = subprocess.run([script, "simulate", "--controls", "dB=9", "--duration", "3",
                          "--output", str(out)], capture_output=True, text=True, timeout=600,
                         cwd=tmp_path)
    assert bad.returncode == 2
    assert bad.stderr.startswith("petrel-mj: error:") and len(bad.stderr.splitlines()) == 1
