"""Calibration (petrel_mj.studies.calibration, ``petrel-mj calibrate``).

- Recovery: a noisy synthetic log made with known coefficients, never seen by the fit, is
  fitted from perturbed starts on both sides: the truth lies inside the 95 % intervals
  and is recovered within 2 %.
- Identifiability: a parameter the log does not excite is reported as not identifiable;
  a pair the log only sees together is named as not separately identifiable.
- Bad logs, keys and files: one-line errors, nothing written.
- The shipped lake vehicle (mjcf/petrel_lake.yaml) glides the Fig. 7 steady state.
"""
from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from petrel_mj import cli, load
from petrel_mj.analysis.equilibrium import eq11_speed
from petrel_mj.engine.sim import STATE_COLUMNS, Simulation
from petrel_mj.params import CONTROL_NAMES, bladder_dB
from petrel_mj.resources import mjcf_path
from petrel_mj.studies import calibration as cal
from petrel_mj.studies import metrics as M
from petrel_mj.studies.spec import StudyError

ROOT = Path(__file__).resolve().parents[1]
TRUTH = {"coefficients.X0": -0.5, "main_mass.l_yh": -0.025}
NOISE = {"eta": 0.02, "theta": 0.005, "u": 0.003, "v": 0.003}  # m, rad, m/s, m/s


def _write_log(path, times, controls, columns, values):
    header = ",".join(("t",) + CONTROL_NAMES + tuple(columns))
    lines = [header] + [",".join(f"{x:.12g}" for x in np.r_[t, c, v])
                        for t, c, v in zip(times, controls, values)]
    Path(path).write_text("\n".join(lines) + "\n")
    return path


def _one_error_line(capsys):
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("petrel-mj: error:"), err
    return lines[0]


@pytest.fixture(scope="module")
def glide_log(tmp_path_factory):
    """Dive 60 s then climb 60 s (bladder +-500 cc, pitch mass +-0.15 m) with the TRUTH
    vehicle; 80 of the 121 one-second rows kept (uneven spacing); noise NOISE added."""
    base = load()
    truth = base.with_overrides(TRUTH)
    d_b = bladder_dB(base, 500e-6)
    dive, climb = {"dB": -d_b, "dlp": 0.15}, {"dB": d_b, "dlp": -0.15}
    sim = Simulation(truth)
    sim.reset(dive, u0=0.05)
    first = sim.run(60.0, 1.0)
    sim.set_controls(climb)
    rows = np.vstack([first, sim.run(60.0, 1.0)[1:]])
    controls = np.array([[dive[c] if t < 60.0 - 1e-9 else climb[c] for c in ("dB", "dlp")]
                         for t in rows[:, 0]])
    full = np.zeros((len(rows), 6))
    full[:, :2] = controls
    rng = np.random.default_rng(20240611)
    # 80 rows: the first, the switch at 60 s (a log has a row where its controls change)
    keep = np.sort(np.r_[0, 60, rng.choice(np.r_[1:60, 61:len(rows)], 78, replace=False)])
    columns = tuple(NOISE)
    idx = [STATE_COLUMNS.index(c) for c in columns]
    values = rows[keep][:, idx] + rng.normal(size=(len(keep), len(columns))) * [NOISE[c] for c in columns]
    values[0] = rows[0, idx]  # the initial state is known
    path = tmp_path_factory.mktemp("log") / "glide.csv"
    return _write_log(path, rows[keep, 0], full[keep], columns, values)


def _calibrate_json(capsys, log, out, *extra):
    code = cli.main(["calibrate", "--log", str(log), "--fit", ",".join(TRUTH), "--output", str(out),
                     "--json", *extra])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    return json.loads(captured.out)


# --------------------------------------------------------------------------- recovery
@pytest.mark.parametrize("start", [{}, {"coefficients.X0": -0.8, "main_mass.l_yh": -0.035}],
                         ids=["table-III-start", "start-beyond-the-truth"])
def test_recovers_known_coefficients_from_a_noisy_log(glide_log, tmp_path, capsys, start):
    sets = [f"--set={k}={v}" for k, v in start.items()]
    out = tmp_path / "fitted.yaml"
    result = _calibrate_json(capsys, glide_log, out, *sets)
    assert result["converged"] is True
    assert result["rms_before"] > 10 * result["rms_after"]
    assert 0.7 < result["rms_after"] < 1.3  # residuals at the noise level it estimated
    for key, truth in TRUTH.items():
        p = result["parameters"][key]
        low, high = p["ci95"]
        assert low < truth < high, (key, p)
        assert abs(p["value"] - truth) < 0.02 * abs(truth), (key, p)
        assert p["initial"] == pytest.approx(start.get(key, load().raw[key.split(".")[0]][key.split(".")[1]]["value"]))
    assert result["not_identifiable"] == [] and result["not_separately_identifiable"] == []
    corr = np.array(result["correlation"])
    assert corr.shape == (2, 2) and np.allclose(np.diag(corr), 1.0) and abs(corr[0, 1]) < 0.95
    for c, level in result["sigma"].items():  # estimated near the truth (transients add a little)
        assert level["from"] == "estimated" and 0.5 < level["value"] / NOISE[c] < 2.0, (c, level)
    # the fitted vehicle: the input file with the fitted values, sources saying what and when
    fitted = load(out)
    raw = yaml.safe_load(out.read_text())
    for key in TRUTH:
        section, name = key.split(".")
        assert fitted.raw[section][name]["value"] == result["parameters"][key]["value"]
        source = raw[section][name]["source"]
        assert source.startswith("fitted by petrel-mj calibrate on ") and str(glide_log) in source
        assert "95 % interval" in source
    assert out.read_text().count("# Sources:") == 1  # the input's comments are kept


def test_sigma_option_and_api_agree(glide_log):
    """--sigma states the noise; the fit is the same least-squares problem, so the values
    match the CLI's up to the weighting, and the interval scales with the residual."""
    log = cal.read_log(glide_log)
    result = cal.calibrate_log(load(), log, list(TRUTH), sigma=NOISE)
    assert all(s["from"] == "given" for s in result.extra["sigma"].values())
    for key, value in zip(result.paths, result.values):
        assert value == pytest.approx(TRUTH[key], rel=0.02)


# --------------------------------------------------------------------- identifiability
def test_unexcited_parameter_is_reported_not_identifiable(tmp_path, capsys):
    """A straight glide never moves the rudder: Z'dv has no effect on it."""
    sim = Simulation(load())
    sim.reset({"dB": -4.9, "dlp": 0.15}, u0=0.05)
    rows = sim.run(40.0, 2.0)
    controls = np.zeros((len(rows), 6))
    controls[:, 0], controls[:, 1] = -4.9, 0.15
    cols = ("eta", "theta", "u")
    noise = np.random.default_rng(7).normal(size=(len(rows), 3)) * [0.01, 0.005, 0.003]
    noise[0] = 0.0
    log = _write_log(tmp_path / "glide.csv", rows[:, 0], controls, cols,
                     rows[:, [STATE_COLUMNS.index(c) for c in cols]] + noise)
    out = tmp_path / "fitted.yaml"
    code = cli.main(["calibrate", "--log", str(log), "--fit", "coefficients.X0,coefficients.Zdv",
                     "--output", str(out), "--json", "--sigma", "eta=0.01", "--sigma", "theta=0.005",
                     "--sigma", "u=0.003", "--set", "coefficients.X0=-0.3"])
    result = json.loads(capsys.readouterr().out)
    assert code == 0
    assert result["not_identifiable"] == ["coefficients.Zdv"]
    zdv = result["parameters"]["coefficients.Zdv"]
    assert zdv["identifiable"] is False and zdv["ci95"] is None
    assert zdv["value"] == zdv["initial"] == 0.68
    assert result["evaluations"] < 40
    x0 = result["parameters"]["coefficients.X0"]
    assert x0["identifiable"] is True and x0["ci95"][0] < -0.34 < x0["ci95"][1]
    assert result["correlation"][0][1] is None
    assert "not identifiable from these data" in yaml.safe_load(out.read_text())["coefficients"]["Zdv"]["source"]


def test_pair_seen_only_together_is_not_separately_identifiable(tmp_path):
    """Near its steady speed a thrust run sees the ratio of thrust to drag, not each."""
    params = load()
    sim = Simulation(params)
    sim.reset({"n": 10.0}, u0=0.95 * eq11_speed(params, 10.0))
    rows = sim.run(30.0, 1.0)
    controls = np.zeros((len(rows), 6))
    controls[:, 3] = 10.0
    rng = np.random.default_rng(5)
    cols = ("u", "eta")
    values = rows[:, [STATE_COLUMNS.index(c) for c in cols]] + rng.normal(size=(len(rows), 2)) * [0.002, 0.01]
    log = cal.read_log(_write_log(tmp_path / "thrust.csv", rows[:, 0], controls, cols, values))
    result = cal.calibrate_log(params.with_overrides({"coefficients.X0": -0.4}), log,
                               ["coefficients.X0", "coefficients.Xn"])
    (a, b, corr), = result.correlated
    assert {a, b} == {"coefficients.X0", "coefficients.Xn"} and abs(corr) > 0.95
    assert any("not separately identifiable" in line for line in cal.summary_lines(result))


def test_more_parameters_than_data_leaves_a_flat_direction():
    jac = np.array([[1.0, 2.0, 0.5], [0.0, 1.0, 1.0]])  # two data, three parameters
    sd, half, corr, unexcited, pairs, flat, _s2 = cal.identifiability(
        jac, np.zeros(2), ["a", "b", "c"], scale_by_residual=False)
    assert flat == ["a", "b", "c"] and np.all(np.isinf(sd)) and not unexcited
    assert len(pairs) == 3 and all(abs(c) == 1.0 for *_ab, c in pairs)


# ------------------------------------------------------------------------- bad input
BAD_LOGS = {
    "no-time": ("dB,dlp,delta_r,n,delta_h,delta_v,u\n0,0,0,0,0,0,0.1\n0,0,0,0,0,0,0.1\n",
                "no time column 't'"),
    "no-controls": ("t,dB,dlp,u\n0,0,0,0.1\n1,0,0,0.1\n", "missing control column(s) delta_r, n, delta_h, delta_v"),
    "not-increasing": ("t,dB,dlp,delta_r,n,delta_h,delta_v,u\n0,0,0,0,0,0,0,0.1\n2,0,0,0,0,0,0,0.1\n"
                       "1,0,0,0,0,0,0,0.1\n", "line 4: t = 1 is not after t = 2 on line 3"),
    "nan": ("t,dB,dlp,delta_r,n,delta_h,delta_v,u\n0,0,0,0,0,0,0,0.1\n1,0,0,0,0,0,0,nan\n",
            "line 3, column 'u': not a finite number ('nan')"),
    "text": ("t,dB,dlp,delta_r,n,delta_h,delta_v,u\n0,0,0,0,0,0,0,0.1\n1,0,0,0,0,0,0,fast\n",
             "line 3, column 'u': 'fast' is not a number"),
    "unknown-column": ("t,dB,dlp,delta_r,n,delta_h,delta_v,Theta\n0,0,0,0,0,0,0,0\n1,0,0,0,0,0,0,0\n",
                       "unknown column 'Theta'"),
    "no-state": ("t,dB,dlp,delta_r,n,delta_h,delta_v\n0,0,0,0,0,0,0\n1,0,0,0,0,0,0\n", "no state column"),
    "one-row": ("t,dB,dlp,delta_r,n,delta_h,delta_v,u\n0,0,0,0,0,0,0,0.1\n", "at least two"),
    "out-of-range": ("t,dB,dlp,delta_r,n,delta_h,delta_v,u\n0,9,0,0,0,0,0,0.1\n1,0,0,0,0,0,0,0.1\n",
                     "line 2: control 'dB' = 9 is outside its range"),
    "empty": ("", "empty log"),
}


@pytest.mark.parametrize("name", list(BAD_LOGS))
def test_bad_logs_give_one_line_errors(tmp_path, capsys, name):
    text, message = BAD_LOGS[name]
    log = tmp_path / "bad.csv"
    log.write_text(text)
    out = tmp_path / "fitted.yaml"
    code = cli.main(["calibrate", "--log", str(log), "--fit", "coefficients.X0", "--output", str(out)])
    line = _one_error_line(capsys)
    assert code == cli.EXIT_USAGE
    assert message in line, line
    assert not out.exists()


GOOD = "t,dB,dlp,delta_r,n,delta_h,delta_v,u\n0,0,0,0,0,0,0,0.1\n1,0,0,0,0,0,0,0.1\n2,0,0,0,0,0,0,0.1\n"


@pytest.mark.parametrize("args, message", [
    (["--fit", "coefficients.Xo"], "unknown parameter 'coefficients.Xo'"),
    (["--fit", "X0"], "did you mean 'coefficients.X0'?"),
    (["--fit", "roll_mass.J"], "'roll_mass.J' is not a number (a vec3)"),
    (["--fit", "controls.dB"], "'controls.dB' is not a number (a range)"),
    (["--fit", "coefficients.X0,coefficients.X0"], "given twice"),
    (["--fit", "coefficients.X0", "--set", "coefficients.X0"], "--set: 'coefficients.X0' is not KEY=VALUE"),
    (["--fit", "coefficients.X0", "--set", "coefficients.Xz=1"], "unknown parameter path 'coefficients.Xz'"),
    (["--fit", "coefficients.X0", "--sigma", "w=0.1"], "--sigma: 'w' is not a state column of the log"),
    (["--fit", "coefficients.X0", "--sigma", "u=-1"], "positive number"),
    (["--fit", "coefficients.X0", "--set", "coefficients.X0=2"], "outside its physical range"),
    ([], "--log needs --fit"),
])
def test_bad_keys_give_one_line_errors(tmp_path, capsys, args, message):
    log = tmp_path / "log.csv"
    log.write_text(GOOD)
    out = tmp_path / "fitted.yaml"
    code = cli.main(["calibrate", "--log", str(log), "--output", str(out), *args])
    line = _one_error_line(capsys)
    assert code == cli.EXIT_USAGE and message in line, line
    assert not out.exists()


def test_log_or_file_not_both(tmp_path, capsys):
    assert cli.main(["calibrate", "--output", str(tmp_path / "x.yaml")]) == cli.EXIT_USAGE
    assert "give --log" in _one_error_line(capsys)
    (tmp_path / "c.yaml").write_text("name: x\n")
    assert cli.main(["calibrate", str(tmp_path / "c.yaml"), "--log", "l.csv",
                     "--output", str(tmp_path / "x.yaml")]) == cli.EXIT_USAGE
    assert "not both" in _one_error_line(capsys)


def test_the_readme_command_on_the_sample_log(tmp_path, capsys, monkeypatch):
    """The README's command on docs/trial_log.csv (copied, with the command run where it
    is, so nothing lands in the checkout) recovers the coefficients the log was made with."""
    import re
    import shlex
    import shutil

    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    found = re.findall(r"`(petrel-mj calibrate --log docs/trial_log\.csv[^`]*)`", readme)
    assert len(found) == 1, found
    argv = shlex.split(found[0])
    (tmp_path / "docs").mkdir()
    shutil.copy(ROOT / "docs" / "trial_log.csv", tmp_path / "docs" / "trial_log.csv")
    monkeypatch.chdir(tmp_path)
    assert cli.main(argv[1:]) == 0, capsys.readouterr().err
    out = tmp_path / argv[argv.index("--output") + 1]
    fitted = load(out)
    for key, truth in TRUTH.items():
        section, name = key.split(".")
        assert fitted.raw[section][name]["value"] == pytest.approx(truth, rel=1e-3), key
    assert "recovers both within 0.1 %" in " ".join(readme.split())


def test_a_log_is_read_in_memory_bounded_by_its_floats(tmp_path):
    """20,000 rows of 13 numbers: the reader's peak allocation stays under twice the file
    (its floats and their copy), not the text and its fields (about 12 times the file)."""
    import tracemalloc

    rng = np.random.default_rng(0)
    n, cols = 20_000, ("eta", "theta", "u", "v", "w", "q")
    data = np.column_stack([np.arange(n) * 0.5, np.zeros((n, 6)), rng.normal(size=(n, 6))])
    path = tmp_path / "long.csv"
    with open(path, "w") as handle:
        handle.write(",".join(("t",) + CONTROL_NAMES + cols) + "\n")
        for row in data:
            handle.write(",".join(repr(float(x)) for x in row) + "\n")
    size = path.stat().st_size
    tracemalloc.start()
    try:
        log = cal.read_log(path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 2 * size, (peak, size)
    np.testing.assert_array_equal(log.t, data[:, 0])
    np.testing.assert_array_equal(log.values, data[:, [7 + cols.index(c) for c in log.columns]])
    assert log.lines[0] == 2 and log.lines[-1] == n + 1


def test_a_log_past_the_step_budget_is_refused_before_any_run(tmp_path, capsys, monkeypatch):
    """A log whose fit would take more than MAX_STEPS steps in all is one line naming the
    log, the first row past the budget and its time; nothing is simulated."""
    from petrel_mj.engine.sim import MAX_STEPS

    def no_run(*_args, **_kwargs):
        raise AssertionError("the model ran")

    monkeypatch.setattr(cal, "simulate_log", no_run)
    log = tmp_path / "month.csv"
    log.write_text(GOOD.replace("2,0,0,0,0,0,0,0.1", "1e7,0,0,0,0,0,0,0.1") + "1e12,0,0,0,0,0,0,0.1\n")
    out = tmp_path / "fitted.yaml"
    code = cli.main(["calibrate", "--log", str(log), "--fit", "coefficients.X0", "--output", str(out)])
    line = _one_error_line(capsys)
    assert code == cli.EXIT_USAGE and not out.exists()
    # the first row past 1e8 / 6 steps of 0.1 s (one parameter: six runs at the least) is line 4
    assert f"{log}, line 4: t = 1e+07 s is 1e+08 time steps of 0.1 s" in line, line
    assert "runs the log at least 6 times" in line and "1e+08 steps" in line, line
    # at the budget exactly it is accepted
    runs = cal.fit_runs(1)
    edge = cal.parse_log(GOOD.replace("2,0,0,0,0,0,0,0.1", f"{MAX_STEPS // runs},0,0,0,0,0,0,0.1"))
    cal.check_log_steps(edge, 1.0, 1)  # one step to t = 1, then MAX_STEPS // runs - 1
    beyond = cal.parse_log(GOOD.replace("2,0,0,0,0,0,0,0.1", f"{MAX_STEPS // runs + 1},0,0,0,0,0,0,0.1"))
    with pytest.raises(cal.CalibrationError, match="line 4: t = "):
        cal.check_log_steps(beyond, 1.0, 1)


def test_log_header_is_escaped_and_a_byte_order_mark_accepted(tmp_path, capsys):
    """A header cell is echoed with its control characters escaped (an ANSI escape cannot
    clear the terminal); a UTF-8 byte order mark is skipped, as the CTD reader skips it."""
    bom = tmp_path / "bom.csv"
    bom.write_bytes(b"\xef\xbb\xbf" + GOOD.encode())
    log = cal.read_log(bom)
    assert log.columns == ("u",) and list(log.t) == [0.0, 1.0, 2.0]
    assert cal.parse_log("\ufeff" + GOOD).columns == ("u",)
    ansi = tmp_path / "ansi.csv"
    ansi.write_text(GOOD.replace(",u\n", ",\x1b[2J\x1b[Hu\n", 1))
    code = cli.main(["calibrate", "--log", str(ansi), "--fit", "coefficients.X0",
                     "--output", str(tmp_path / "fitted.yaml")])
    line = _one_error_line(capsys)
    assert code == cli.EXIT_USAGE and "\x1b" not in line
    assert "unknown column '\\x1b[2J\\x1b[Hu'" in line, line


# ------------------------------------------------------------------------ the pieces
def test_noise_level_of_white_noise_on_a_smooth_signal():
    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(0.5, 2.0, 400))
    x = 0.3 * np.sin(t / 40.0) + 0.01 * t + rng.normal(0.0, 0.01, t.size)
    assert cal.noise_level(t, x) == pytest.approx(0.01, rel=0.15)
    psi = np.mod(0.05 * t + rng.normal(0.0, 0.002, t.size) + np.pi, 2 * np.pi) - np.pi  # wraps
    assert cal.noise_level(t, psi, angle=True) == pytest.approx(0.002, rel=0.2)


def test_simulate_log_steps_to_any_time():
    """On the time-step grid the log replay is Simulation.run itself; off the grid the last,
    shorter step lands on the logged time."""
    params = load()
    sim = Simulation(params)
    sim.reset({"dB": 7.0, "dlp": 0.1, "delta_v": 0.7}, u0=0.1)
    rows = sim.run(10.0, 1.0)
    controls = np.tile([7.0, 0.1, 0.0, 0.0, 0.0, 0.7], (len(rows), 1))
    log = cal.parse_log("\n".join(["t," + ",".join(CONTROL_NAMES) + ",u"] + [
        ",".join(repr(float(x)) for x in np.r_[r[0], c, r[7]]) for r, c in zip(rows, controls)]))
    replay = cal.simulate_log(params, log)
    np.testing.assert_allclose(replay, rows, rtol=0, atol=1e-12)
    times = np.array([0.0, 0.013, 0.5, 1.0, 3.37, 5.0])
    off = cal.parse_log("\n".join(["t," + ",".join(CONTROL_NAMES) + ",u"] + [
        ",".join(repr(float(x)) for x in np.r_[t, controls[0], 0.1]) for t in times]))
    replay = cal.simulate_log(params, off)
    np.testing.assert_allclose(replay[:, 0], times)
    for t, row in zip(times, replay):
        if t in (1.0, 5.0):
            np.testing.assert_allclose(row[1:], rows[int(t), 1:], rtol=0, atol=1e-4)


def test_fitted_file_keeps_layout_and_reads_back(tmp_path):
    text = ("# a comment\nname: v\nsection:\n  a: {value: 1.0, unit: m, source: \"x\"}  # kept\n"
            "  b:\n    value: 2.0\n    unit: \"-\"\n    source: y\n  c: {value: 3.0, unit: m, source: z}\n")
    changes = {"section.a": {"value": 1e-05, "unit": "m", "source": "new \"quoted\": a"},
               "section.b": {"value": -2.5, "unit": "-", "source": "new b"}}
    out = cal.edit_vehicle_text(text, changes, name="w", header="# top\n")
    assert out.startswith("# top\n# a comment\n") and "# kept" in out
    data = yaml.safe_load(out)
    assert data["name"] == "w" and data["section"]["a"]["value"] == 1e-05
    assert data["section"]["a"]["source"] == "new \"quoted\": a"
    assert data["section"]["b"] == {"value": -2.5, "unit": "-", "source": "new b"}
    assert data["section"]["c"] == {"value": 3.0, "unit": "m", "source": "z"}


def test_physical_ranges():
    params = load()
    low, high, why = cal.physical_range("coefficients.X0", -0.34, params)
    assert (low, high) == (pytest.approx(-3.4), 0.0) and "drag" in why
    low, high, _ = cal.physical_range("main_mass.l_yh", -0.02, params)
    assert high == pytest.approx(math.sqrt(0.06 / math.pi)) and low == -high
    assert cal.physical_range("environment.rho", 1000.0, params)[:2] == (990.0, 1035.0)
    with pytest.raises(cal.CalibrationError, match="outside its physical range"):
        cal.physical_range("coefficients.Mq", 0.1, params)


# ------------------------------------------------------------------- calibration file
def test_calibration_file_recovers_targets_made_by_a_known_vehicle(tmp_path, capsys):
    truth = load().with_overrides(TRUTH)
    dive = {"controls": {"dB": -4.905, "dlp": 0.15}}
    made = M.run_trim(truth, dive, None, 0)
    spec = tmp_path / "cal.yaml"
    spec.write_text(
        "name: synthetic\n"
        "fit: [coefficients.X0, main_mass.l_yh]\n"
        "scenarios:\n"
        "  dive: {trim: {controls: {dB: -4.905, dlp: 0.15}}}\n"
        "targets:\n"
        f"  rate: {{metric: dive.climb_rate, value: {made['climb_rate']!r}, sigma: 0.001}}\n"
        f"  pitch: {{metric: dive.pitch, value: {made['pitch']!r}, sigma: 0.1}}\n"
        "checks:\n"
        f"  speed: {{metric: dive.glide_speed, value: {made['glide_speed']!r}}}\n")
    out = tmp_path / "fitted.yaml"
    assert cli.main(["calibrate", str(spec), "--output", str(out), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    for key, value in TRUTH.items():
        p = result["parameters"][key]
        assert p["value"] == pytest.approx(value, rel=1e-4) and p["ci95"][0] < value < p["ci95"][1]
    assert result["checks"]["speed"]["after"] == pytest.approx(made["glide_speed"], rel=1e-4)
    assert load(out).name == "synthetic"


_DIVE = "  dive: {trim: {controls: {dB: -4.905, dlp: 0.15}}}"
_TARGET = "  r: {metric: dive.pitch, value: 1, sigma: 1}"


@pytest.mark.parametrize("lines, line, message", [
    (["fit: [coefficients.Xo]", "scenarios:", _DIVE, "targets:", _TARGET], 2,
     "unknown parameter 'coefficients.Xo'"),
    (["fit: [coefficients.X0]", "scenarios:", _DIVE, "targets:",
      "  r: {metric: dive.speed, value: 1, sigma: 1}"], 6, "unknown metric 'speed'"),
    (["fit: [coefficients.X0]", "scenarios:", _DIVE, "targets:",
      "  r: {metric: glide.pitch, value: 1, sigma: 1}"], 6, "unknown scenario 'glide'"),
    (["fit: [coefficients.X0]", "scenarios:", _DIVE, "targets:",
      "  r: {metric: dive.pitch, value: 1, sigma: -1}"], 6, "must be > 0"),
    (["fit: [coefficients.X0]", "set: {coefficients.Ya: fast}", "scenarios:", _DIVE, "targets:",
      _TARGET], 3, "coefficients.Ya"),
    (["fit: [coefficients.X0]", "scenarios:", "  dive: {trim: {controls: {dB: -9, dlp: 0.15}}}",
      "targets:", _TARGET], 4, "outside its Table I range"),
    (["fit: [coefficients.X0]", "scenarios:", _DIVE, "  spare: {trim: {controls: {}}}", "targets:",
      _TARGET], 5, "scenario 'spare' is not used"),
])
def test_calibration_file_errors_name_the_line(tmp_path, lines, line, message):
    path = tmp_path / "bad.yaml"
    path.write_text("\n".join(["name: bad"] + lines) + "\n")
    with pytest.raises(StudyError) as info:
        cal.load_calibration(path)
    text = str(info.value)
    assert text.startswith(f"{path}, line {line}: ") and message in text, text


# ------------------------------------------------------------------- the lake vehicle
def test_lake_vehicle_glides_the_fig7_steady_state():
    lake = load(mjcf_path("petrel_lake.yaml"))
    base = load()
    assert lake.name == "petrel_lake"
    changed = {f"{s}.{k}" for s, entries in lake.raw.items() if isinstance(entries, dict)
               for k, e in entries.items() if e != base.raw[s][k]}
    assert changed == {"coefficients.X0", "main_mass.l_yh"}
    for path in changed:
        section, key = path.split(".")
        assert lake.raw[section][key]["source"].startswith("fitted by petrel-mj calibrate on ")
    dive = M.run_trim(lake, {"controls": {"dB": -bladder_dB(lake, 500e-6), "dlp": 0.15}}, None, 0)
    assert dive["climb_rate"] == pytest.approx(-0.18, abs=1e-6)
    assert dive["pitch"] == pytest.approx(-33.0, abs=1e-4)


def test_lake_script_spec_is_a_valid_calibration_file(tmp_path):
    spec = importlib.util.spec_from_file_location("calibrate_lake", ROOT / "scripts" / "calibrate_lake.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    path = tmp_path / "lake.yaml"
    assert module.main(["--spec", str(path)]) == 0
    calibration = cal.load_calibration(path)
    assert [p.path for p in calibration.parameters] == ["coefficients.X0", "main_mass.l_yh"]
    assert [t.name for t in calibration.targets] == ["vertical_speed", "pitch"]
    assert "turning_circle_one_fin" in [c.name for c in calibration.checks]
