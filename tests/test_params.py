"""Validation of the vehicle YAML loader (petrel_mj.params)."""
from __future__ import annotations

import copy
import dataclasses
import math

import numpy as np
import pytest
import yaml

from petrel_mj import Simulation, frames
from petrel_mj.hydro import layout
from petrel_mj.errors import ControlError, ParameterError
from petrel_mj.params import (CONTROL_NAMES, DEFAULT_VEHICLE, VehicleParams, control_vector,
                              from_dict, load, mass_properties)


# --------------------------------------------------------------------------- helpers


@pytest.fixture(scope="module")
def default_raw():
    return yaml.safe_load(DEFAULT_VEHICLE.read_text())


@pytest.fixture
def raw(default_raw):
    """A fresh, modifiable copy of the default vehicle mapping."""
    return copy.deepcopy(default_raw)


@pytest.fixture(scope="module")
def params():
    return load()


def _write(tmp_path, raw, name="vehicle.yaml"):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    return path


def _load_error(tmp_path, raw, key, *fragments):
    """Write ``raw``, load it, and check the ParameterError names key, file and fragments."""
    path = _write(tmp_path, raw)
    with pytest.raises(ParameterError) as info:
        load(path)
    msg = str(info.value)
    assert f"'{key}'" in msg, msg
    assert str(path) in msg, msg
    for fragment in fragments:
        assert fragment in msg, msg
    return msg


# --------------------------------------------------------------------------- structure


def test_default_file_round_trips_through_a_copy(tmp_path, raw):
    """The helper itself: an unmodified dumped copy loads (so failures below are the edits)."""
    p = load(_write(tmp_path, raw))
    assert p.source == str(tmp_path / "vehicle.yaml")
    assert p.mass == pytest.approx(129.56, abs=1e-9)


def test_unknown_top_level_section(tmp_path, raw):
    raw["bogus_section"] = {"x": {"value": 1.0, "unit": "m", "source": "test"}}
    _load_error(tmp_path, raw, "bogus_section", "unknown section")


def test_unknown_key_in_section(tmp_path, raw):
    raw["geometry"]["Q"] = {"value": 1.0, "unit": "m", "source": "test"}
    _load_error(tmp_path, raw, "geometry.Q", "unknown key")


def test_missing_key(tmp_path, raw):
    del raw["main_mass"]["m"]
    _load_error(tmp_path, raw, "main_mass.m", "missing key")


@pytest.mark.parametrize("section", ["servos", "coefficients", "environment"])
def test_missing_section(tmp_path, raw, section):
    del raw[section]
    _load_error(tmp_path, raw, section, "missing section")


def test_missing_field_of_an_entry(tmp_path, raw):
    del raw["geometry"]["L"]["unit"]
    _load_error(tmp_path, raw, "geometry.L", "unit")


def test_section_that_is_not_a_mapping(tmp_path, raw):
    raw["geometry"] = [1, 2, 3]
    _load_error(tmp_path, raw, "geometry", "mapping")


def test_top_level_not_a_mapping(tmp_path):
    path = tmp_path / "list.yaml"
    path.write_text("- 1\n- 2\n")
    with pytest.raises(ParameterError, match="top level") as info:
        load(path)
    assert str(path) in str(info.value)


# --------------------------------------------------------------------------- values


def test_string_where_a_number_is_expected(tmp_path, raw):
    raw["main_mass"]["m"]["value"] = "119.18"
    _load_error(tmp_path, raw, "main_mass.m", "expected a number")


def test_bool_where_a_number_is_expected(tmp_path, raw):
    raw["environment"]["rho"]["value"] = True
    assert "value: true" in _write(tmp_path, raw).read_text()  # a YAML bool, not a string
    _load_error(tmp_path, raw, "environment.rho", "expected a number")


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_scalar(tmp_path, raw, bad):
    raw["coefficients"]["X0"]["value"] = bad
    text = _write(tmp_path, raw).read_text()
    assert ".nan" in text or ".inf" in text  # really the YAML spelling
    _load_error(tmp_path, raw, "coefficients.X0", "not finite")


def test_non_finite_written_by_hand(tmp_path):
    """The YAML literal `.nan` typed into the file, not produced by safe_dump."""
    text = DEFAULT_VEHICLE.read_text().replace("l_b: {value: 1.30,", "l_b: {value: .nan,")
    assert ".nan" in text
    path = tmp_path / "hand.yaml"
    path.write_text(text)
    with pytest.raises(ParameterError) as info:
        load(path)
    assert "'geometry.l_b'" in str(info.value) and str(path) in str(info.value)


def test_non_finite_inertia_component(tmp_path, raw):
    raw["main_mass"]["J"]["value"][1] = math.inf
    _load_error(tmp_path, raw, "main_mass.J[1]", "not finite")


@pytest.mark.parametrize("section", ["main_mass", "pitch_mass", "roll_mass"])
def test_negative_mass(tmp_path, raw, section):
    raw[section]["m"]["value"] = -1.0
    _load_error(tmp_path, raw, f"{section}.m", "> 0")


def test_zero_area(tmp_path, raw):
    raw["geometry"]["S"]["value"] = 0.0
    _load_error(tmp_path, raw, "geometry.S", "> 0")


def test_negative_added_mass_diagonal(tmp_path, raw):
    raw["added_mass"]["l11"]["value"] = -1.0
    _load_error(tmp_path, raw, "added_mass.l11", ">= 0")


def test_inertia_violating_triangle_inequality(tmp_path, raw):
    raw["main_mass"]["J"]["value"] = [1.0, 1.0, 5.0]
    _load_error(tmp_path, raw, "main_mass.J", "triangle")


def test_inertia_on_the_triangle_boundary_is_accepted(tmp_path, raw):
    """A + B = C (a thin plate) is physical; only A + B < C is rejected."""
    raw["pitch_mass"]["J"]["value"] = [1.0, 1.0, 2.0]
    assert load(_write(tmp_path, raw)).pitch_mass.J == (1.0, 1.0, 2.0)


def test_non_positive_inertia(tmp_path, raw):
    raw["roll_mass"]["J"]["value"] = [0.0, 0.0013, 0.0015]
    _load_error(tmp_path, raw, "roll_mass.J", "> 0")


def test_inertia_of_the_wrong_length(tmp_path, raw):
    raw["roll_mass"]["J"]["value"] = [0.0026, 0.0013]
    _load_error(tmp_path, raw, "roll_mass.J", "list of 3")


@pytest.mark.parametrize("section,key,unit", [("geometry", "L", "cm"),
                                              ("main_mass", "m", "g"),
                                              ("controls", "delta_v", "deg")])
def test_wrong_unit(tmp_path, raw, section, key, unit):
    raw[section][key]["unit"] = unit
    _load_error(tmp_path, raw, f"{section}.{key}", "unit", unit)


@pytest.mark.parametrize("bounds", [[7.0, -7.0], [3.0, 3.0]])
def test_range_low_not_below_high(tmp_path, raw, bounds):
    raw["controls"]["dB"]["value"] = bounds
    _load_error(tmp_path, raw, "controls.dB", "low < high")


def test_range_must_contain_zero(tmp_path, raw):
    raw["controls"]["n"]["value"] = [1.0, 17.0]
    _load_error(tmp_path, raw, "controls.n", "contain 0")


def test_added_mass_not_positive_semidefinite(tmp_path, raw):
    raw["added_mass"]["l26"]["value"] = 1.0e4
    _load_error(tmp_path, raw, "added_mass", "positive semi-definite")


def test_added_mass_psd_check_is_not_triggered_by_the_default(params):
    assert np.linalg.eigvalsh(params.added_mass_matrix()).min() >= 0


def test_file_that_does_not_exist(tmp_path):
    path = tmp_path / "no_such_vehicle.yaml"
    with pytest.raises(ParameterError) as info:
        load(path)
    assert str(path) in str(info.value)
    assert "cannot read" in str(info.value)


def test_file_that_is_not_valid_yaml(tmp_path):
    path = tmp_path / "broken.yaml"
    path.write_text("name: petrel\ngeometry: {L: [1, 2\n")
    with pytest.raises(ParameterError) as info:
        load(path)
    assert str(path) in str(info.value)
    assert "not valid YAML" in str(info.value)


def test_from_dict_names_its_source(raw):
    raw["geometry"]["D"]["value"] = -0.18
    with pytest.raises(ParameterError) as info:
        from_dict(raw, source="my-dict")
    assert "my-dict" in str(info.value) and "'geometry.D'" in str(info.value)


# --------------------------------------------------------------------------- the default vehicle


def test_default_file_loads(params):
    assert isinstance(params, VehicleParams)
    assert params.source == str(DEFAULT_VEHICLE)
    assert params.name == "petrel"
    assert set(params.control_ranges) == set(CONTROL_NAMES)


def test_total_mass(params):
    assert params.mass == pytest.approx(129.56, abs=1e-9)


def _mujoco_x_g(p):
    """x_G of the compiled MuJoCo vehicle (its own mass bookkeeping, not params.mass_properties)."""
    sim = Simulation(p, scene=False)
    return float(frames.mujoco_to_paper(sim.data.subtree_com[sim.index.hull_body])[0])


def test_centre_of_gravity_is_trimmed(params):
    assert params.l_xh == pytest.approx(-0.04505, abs=1e-5)  # docs/model.md#main-mass-trim
    _m, r_g, _j = mass_properties(params)
    assert abs(r_g[0]) < 1e-12
    assert abs(_mujoco_x_g(params)) < 1e-6  # the servos hold the masses to ~3e-5 m


def test_centre_of_gravity_check_detects_an_untrimmed_hull(tmp_path, raw, params):
    """The trim above is not automatic: l_xh = 0 moves x_G forward by m_h |l_xh| / m."""
    raw["main_mass"]["l_xh"]["value"] = 0.0
    p = load(_write(tmp_path, raw))
    expected = params.main_mass.m * -params.l_xh / params.mass  # 0.0438 m
    assert expected > 0.04
    assert mass_properties(p)[1][0] == pytest.approx(expected, rel=1e-9)
    assert _mujoco_x_g(p) == pytest.approx(expected, rel=1e-4)


def test_hydro_vector(params):
    c = params.hydro_vector()
    assert c.shape == (layout.SIZE,)
    assert c[layout.ZDV] == 0.68
    assert c[layout.MDV] == 0.21
    for name in ("Zp", "Kb", "Kq", "Kdv", "Mp"):
        assert c[layout.INDEX[name]] == 0.0, name
    assert c[layout.RHO] == 1000.0
    assert (c[layout.L], c[layout.S], c[layout.D], c[layout.LB]) == (3.19, 0.06, 0.18, 1.30)
    assert c[layout.YA] == 10.0 and c[layout.X0] == -0.34 and c[layout.NDH] == 0.21
    for name, _unit in layout.NAMES:
        if name in params.coefficients:
            assert c[layout.INDEX[name]] == params.coefficients[name], name


def test_with_overrides_changes_one_value(params):
    new = params.with_overrides({"coefficients.Ya": 11})
    assert new.coefficients["Ya"] == 11.0
    assert params.coefficients["Ya"] == 10.0  # the original is untouched
    assert {k: v for k, v in new.coefficients.items() if k != "Ya"} == \
        {k: v for k, v in params.coefficients.items() if k != "Ya"}
    for field in dataclasses.fields(VehicleParams):
        if field.name in ("coefficients", "source", "raw"):
            continue
        assert getattr(new, field.name) == getattr(params, field.name), field.name
    diff = np.flatnonzero(new.hydro_vector() != params.hydro_vector())
    assert diff.tolist() == [layout.YA]


def test_with_overrides_is_validated(params):
    with pytest.raises(ParameterError) as info:
        params.with_overrides({"main_mass.m": -1.0})
    assert "'main_mass.m'" in str(info.value)


@pytest.mark.parametrize("path", ["coefficients.Yz", "nosuch.m", "Ya", "coefficients.Ya.value",
                                  "name"])
def test_with_overrides_unknown_path(params, path):
    with pytest.raises(ParameterError) as info:
        params.with_overrides({path: 1.0})
    assert f"'{path}'" in str(info.value)


# --------------------------------------------------------------------------- control_vector


def test_control_vector_fills_zeros(params):
    out = control_vector({"dB": 7, "delta_v": 0.7}, params)
    assert out == {"dB": 7.0, "dlp": 0.0, "delta_r": 0.0, "n": 0.0, "delta_h": 0.0,
                   "delta_v": 0.7}


def test_control_vector_accepts_the_range_ends(params):
    lo, hi = params.control_ranges["dB"]
    assert control_vector({"dB": lo}, params)["dB"] == lo
    assert control_vector({"dB": hi}, params)["dB"] == hi


def test_control_vector_unknown_name(params):
    with pytest.raises(ControlError, match="'dX'"):
        control_vector({"dX": 1.0}, params)


@pytest.mark.parametrize("name,value,range_text", [("dB", 9.0, "[-7, 7]"),
                                                   ("dB", -7.5, "[-7, 7]"),
                                                   ("dlp", 0.3, "[-0.2, 0.2]"),
                                                   ("n", 18.0, "[-17, 17]")])
def test_control_vector_out_of_range(params, name, value, range_text):
    with pytest.raises(ControlError) as info:
        control_vector({name: value}, params)
    msg = str(info.value)
    assert f"'{name}'" in msg and range_text in msg and "range" in msg, msg


@pytest.mark.parametrize("value", [math.nan, math.inf, np.float32("inf")])
def test_control_vector_non_finite(params, value):
    with pytest.raises(ControlError, match="'dB'.*not finite"):
        control_vector({"dB": value}, params)


@pytest.mark.parametrize("value", ["seven", "7", "nan", b"7", None, [1.0], {}])
def test_control_vector_not_a_number(params, value):
    with pytest.raises(ControlError, match="'dB'.*expected a number"):
        control_vector({"dB": value}, params)


# --------------------------------------------------------------------------- known package bugs


def test_control_vector_rejects_bool(params):
    with pytest.raises(ControlError):
        control_vector({"dB": True}, params)


def test_file_that_is_not_text(tmp_path):
    path = tmp_path / "binary.yaml"
    path.write_bytes(b"\xff\xfe\x00binary")
    with pytest.raises(ParameterError) as info:
        load(path)
    assert str(path) in str(info.value)


# --------------------------------------------------------------------------- the parse cache
def test_load_parses_a_file_once_and_sees_every_change(tmp_path, raw, monkeypatch):
    """load() parses an unchanged text once (petrel_mj.params._PARSED); a rewritten file
    (even of the same size, at once) is parsed again, and a caller changing what it got
    does not change the next load."""
    from petrel_mj import params as P
    parses = []
    real = P.parse
    monkeypatch.setattr(P, "parse", lambda *a: parses.append(a) or real(*a))
    path = _write(tmp_path, raw)
    first = load(path)
    first.raw["hull"]["radius"] = -1.0  # the caller's copy only
    first.coefficients["Ya"] = 0.0
    second = load(path)
    assert len(parses) == 1
    assert second.coefficients["Ya"] != 0.0
    assert second.raw["hull"] == raw["hull"]
    text = path.read_text()
    same_size = text.replace("Ya:\n    value: 10.0\n", "Ya:\n    value: 10.5\n")
    assert same_size != text and len(same_size) == len(text)
    path.write_text(same_size)
    third = load(path)
    assert len(parses) == 2 and third.coefficients["Ya"] == 10.5
    raw["coefficients"]["Ya"]["value"] = "not a number"
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    with pytest.raises(ParameterError, match="Ya"):
        load(path)
    path.unlink()
    with pytest.raises(ParameterError, match="vehicle.yaml"):
        load(path)
