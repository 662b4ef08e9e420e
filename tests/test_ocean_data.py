"""Readers of ocean data files (petrel_mj.ocean_data), against known answers.

CTD casts against TEOS-10 called directly and its published check value, NetCDF grids built
here from analytic fields (every mapping of frame, units and axis order checked), current
tables, and each reader through an environment file's mapping.
"""
from __future__ import annotations

import math

import gsw
import numpy as np
import pytest
import xarray as xr

from petrel_mj import ocean_data as od
from petrel_mj.environment import environment_from_mapping
from petrel_mj.errors import EnvironmentInputError

R = 6_371_000.0
M_PER_DEG = R * math.pi / 180.0  # 111 194.9 m: one degree of latitude on the 6371 km sphere


def write(path, text: str):
    path.write_text(text)
    return path


# ------------------------------------------------------------------------------------ CTD
CAST = """# a made-up cast, rows out of order
depth,temperature,salinity,oxygen
10,18.0,35.2,5.1
0,20.0,35.0,5.0
1000,4.0,34.6,3.0
200,12.0,35.4,4.0
"""


def test_ctd_matches_teos10_called_directly(tmp_path):
    lat, lon = 30.0, -40.0
    cast = od.read_ctd(write(tmp_path / "ctd.csv", CAST), latitude=lat, longitude=lon)
    depth = np.array([1000.0, 200.0, 10.0, 0.0])  # deepest first: eta increasing
    t = np.array([4.0, 12.0, 18.0, 20.0])
    sp = np.array([34.6, 35.4, 35.2, 35.0])
    p = gsw.p_from_z(-depth, lat)
    sa = gsw.SA_from_SP(sp, p, lon, lat)
    rho = gsw.rho(sa, gsw.CT_from_t(sa, t, p), p)
    np.testing.assert_allclose(cast["eta"], -depth, atol=1e-12)
    np.testing.assert_allclose(cast["rho"], rho, rtol=1e-13)
    np.testing.assert_allclose(cast["pressure"], p * 1e4, rtol=1e-13)
    np.testing.assert_array_equal(cast["temperature"], t)
    assert cast["pressure"][-1] == 0.0 and 1e7 < cast["pressure"][0] < 1.02e7  # ~1008 dbar


def test_ctd_published_teos10_density(tmp_path):
    # IAPWS-08 / TEOS-10 check value: standard seawater SA = 35.16504 g/kg (SP = 35) at
    # 0 degC and sea pressure 0 has density 1028.107 20 kg/m^3. At (0 N, 0 E) the absolute
    # salinity anomaly adds 0.0006 g/kg (0.0004 kg/m^3); the 75-term rho is within 1e-3.
    cast = od.read_ctd(write(tmp_path / "c.csv", "depth,temperature,salinity\n0,0,35\n"))
    assert cast["rho"][0] == pytest.approx(1028.10720, abs=3e-3)
    assert cast["eta"].tolist() == [0.0] and cast["pressure"].tolist() == [0.0]


def test_ctd_pressure_is_rho_g_depth(tmp_path):
    text = "depth,temperature,salinity\n0,15,35\n500,8,35\n1000,5,35\n2000,3,35\n"
    lat = 45.0
    cast = od.read_ctd(write(tmp_path / "c.csv", text), latitude=lat)
    depth = -cast["eta"]
    hydrostatic = cast["rho"].mean() * gsw.grav(lat, 0.0) * depth
    np.testing.assert_allclose(cast["pressure"][:-1], hydrostatic[:-1], rtol=0.01)


def test_ctd_pressure_column_gives_the_depth_columns_answer(tmp_path):
    lat, lon = -20.0, 100.0
    by_depth = od.read_ctd(write(tmp_path / "d.csv", CAST), latitude=lat, longitude=lon)
    dbar = by_depth["pressure"] / 1e4
    rows = "".join(f"{float(p)!r},{t!r},{s!r}\n" for p, t, s in zip(
        dbar, [4.0, 12.0, 18.0, 20.0], [34.6, 35.4, 35.2, 35.0]))
    by_pressure = od.read_ctd(write(tmp_path / "p.csv", "pressure [dbar],temperature,salinity\n"
                                    + rows), latitude=lat, longitude=lon)
    for key in ("eta", "rho", "pressure", "temperature"):
        np.testing.assert_allclose(by_pressure[key], by_depth[key], rtol=1e-9, atol=1e-6)


@pytest.mark.parametrize("rows, words", [
    ("0,20,35\n10,19,43\n", ["line 3", "salinity", "43"]),
    ("0,20,35\n10,abc,35\n", ["line 3", "temperature", "abc"]),
    ("0,20,35\n10,41,35\n", ["line 3", "temperature", "41"]),
    ("-5,20,35\n", ["line 2", "depth", "-5"]),
    ("0,20,35\n13000,2,35\n", ["line 3", "depth", "13000"]),
    ("0,20,35\n10,19,35\n10,18,35\n", ["depth", "10", "lines 3 and 4"]),
    ("0,20\n", ["line 2", "2 fields"]),
    ("", ["no rows"]),
])
def test_ctd_bad_rows_are_named(tmp_path, rows, words):
    path = write(tmp_path / "bad.csv", "depth,temperature,salinity\n" + rows)
    with pytest.raises(EnvironmentInputError) as err:
        od.read_ctd(path)
    message = str(err.value)
    assert str(path) in message and "\n" not in message
    for word in words:
        assert word in message, message


def test_ctd_missing_column_and_bad_unit(tmp_path):
    with pytest.raises(EnvironmentInputError, match=r"missing \['salinity'\]"):
        od.read_ctd(write(tmp_path / "a.csv", "depth,temperature\n0,20\n"))
    with pytest.raises(EnvironmentInputError, match="'depth' is in 'ft'"):
        od.read_ctd(write(tmp_path / "b.csv", "depth (ft),temperature,salinity\n0,20,35\n"))


# ------------------------------------------------------------------------------- NetCDF
TIMES = np.array(["2024-03-01T00:00", "2024-03-01T06:00", "2024-03-01T12:00"],
                 dtype="datetime64[ns]")
DEPTHS = np.array([0.0, 10.0, 50.0, 200.0])
LATS = np.array([43.0, 43.25, 43.5])
LONS = np.array([5.0, 5.5])


def east(t, d, lat, lon):
    return 0.002 * d + 1e-5 * t + 0.1 * (lon - 5.0)


def north(t, d, lat, lon):
    return -0.001 * d + 0.4 * (lat - 43.0) + 0.05


def up(t, d, lat, lon):
    return 1e-4 * d - 1e-6 * t


def grid(times=TIMES, depths=DEPTHS, lats=LATS, lons=LONS):
    seconds = (times - times[0]) / np.timedelta64(1, "s")
    return np.meshgrid(seconds, depths, lats, lons, indexing="ij")


def cmems(w=False, order=("longitude", "time", "latitude", "depth")) -> xr.Dataset:
    dims = ("time", "depth", "latitude", "longitude")
    g = grid()
    data = {"uo": (dims, east(*g), {"units": "m s-1", "standard_name": "eastward_sea_water_velocity"}),
            "vo": (dims, north(*g), {"units": "m s-1"})}
    if w:
        data["wo"] = (dims, up(*g), {"units": "m/s"})
    ds = xr.Dataset(data, coords={
        "time": TIMES, "depth": ("depth", DEPTHS, {"positive": "down", "units": "m"}),
        "latitude": ("latitude", LATS, {"units": "degrees_north"}),
        "longitude": ("longitude", LONS, {"units": "degrees_east"})})
    return ds.transpose(*order)


def check_grid(out, w=False):
    """Every value of ``out`` against the analytic fields, mapped to (xi, eta, zeta)."""
    assert set(out) == {"t", "eta", "zeta", "xi", "values"}
    np.testing.assert_array_equal(out["t"], [0.0, 21600.0, 43200.0])
    np.testing.assert_array_equal(out["eta"], [-200.0, -50.0, -10.0, 0.0])
    np.testing.assert_allclose(out["xi"], M_PER_DEG * np.array([0.0, 0.25, 0.5]), rtol=1e-12)
    np.testing.assert_allclose(out["zeta"], M_PER_DEG * math.cos(math.radians(43.0))
                               * np.array([0.0, 0.5]), rtol=1e-12)
    v = out["values"]
    assert v.shape == (3, 4, 2, 3, 3) and v.dtype == np.float64
    t, d, lon, lat = np.meshgrid(out["t"], -out["eta"], LONS, LATS, indexing="ij")
    np.testing.assert_allclose(v[..., 0], north(t, d, lat, lon), atol=1e-12)  # xi: north
    np.testing.assert_allclose(v[..., 2], east(t, d, lat, lon), atol=1e-12)   # zeta: east
    np.testing.assert_allclose(v[..., 1], up(t, d, lat, lon) if w else 0.0, atol=1e-12)


def test_netcdf_cmems_names_in_a_scrambled_order(tmp_path):
    cmems().to_netcdf(tmp_path / "c.nc")
    check_grid(od.read_current_netcdf(tmp_path / "c.nc"))
    cmems(w=True, order=("depth", "longitude", "latitude", "time")).to_netcdf(tmp_path / "w.nc")
    check_grid(od.read_current_netcdf(tmp_path / "w.nc"), w=True)


def test_one_degree_of_latitude(tmp_path):
    ds = xr.Dataset({"u": (("lat", "lon"), np.zeros((2, 2))), "v": (("lat", "lon"), np.ones((2, 2)))},
                    coords={"lat": [10.0, 11.0], "lon": [0.0, 1.0]})
    ds.to_netcdf(tmp_path / "d.nc")
    out = od.read_current_netcdf(tmp_path / "d.nc")
    assert out["xi"][1] == pytest.approx(111195.0, abs=1.0)
    assert out["zeta"][1] == pytest.approx(111195.0 * math.cos(math.radians(10.0)), abs=1.0)
    assert out["t"].tolist() == [0.0] and out["eta"].tolist() == [0.0]


def test_netcdf_hycom_names_standard_names_decreasing_axes_cf_time(tmp_path):
    # axes stored decreasing (depth from the bottom, latitude from the north) and the time in
    # CF "hours since"; velocities found by standard_name only, on a NetCDF3 file (scipy)
    g = grid()
    dims = ("time", "depth", "latitude", "longitude")
    flip = (slice(None), slice(None, None, -1), slice(None, None, -1), slice(None))
    ds = xr.Dataset({
        "eastvel": (dims, east(*g)[flip], {"standard_name": "eastward_sea_water_velocity",
                                           "units": "m/s"}),
        "northvel": (dims, north(*g)[flip], {"standard_name": "northward_sea_water_velocity"}),
        "vertvel": (dims, up(*g)[flip], {"standard_name": "upward_sea_water_velocity"})},
        coords={"time": ("time", [6.0, 12.0, 18.0], {"units": "hours since 2024-03-01"}),
                "depth": DEPTHS[::-1], "latitude": LATS[::-1], "longitude": LONS})
    ds.to_netcdf(tmp_path / "h.nc", engine="scipy", format="NETCDF3_64BIT")
    check_grid(od.read_current_netcdf(tmp_path / "h.nc"), w=True)


def test_netcdf_water_u_names_and_elevation(tmp_path):
    ds = xr.Dataset({"water_u": (("elevation",), [0.3, 0.2, 0.1]),
                     "water_v": (("elevation",), [-0.1, 0.0, 0.1])},
                    coords={"elevation": [-30.0, -20.0, 0.0]})
    ds.to_netcdf(tmp_path / "e.nc")
    out = od.read_current_netcdf(tmp_path / "e.nc")
    assert out["eta"].tolist() == [-30.0, -20.0, 0.0]  # a height: eta as is
    assert out["values"].shape == (1, 3, 1, 1, 3)
    np.testing.assert_array_equal(out["values"][0, :, 0, 0], [[-0.1, 0, 0.3], [0, 0, 0.2],
                                                              [0.1, 0, 0.1]])


def test_netcdf_explicit_variables_and_metres(tmp_path):
    # NEMO-like names; x (east) and y (north) in km on dimensions without coordinate names
    x = np.array([0.0, 2.0, 4.0])
    y = np.array([0.0, 1.0])
    depth = np.array([5.0, 15.0])
    ud = xr.Dataset({
        "vozocrtx": (("deptht", "ny", "nx"), np.broadcast_to(0.1 * x, (2, 2, 3)).copy(),
                     {"units": "cm/s"}),
        "vomecrty": (("deptht", "ny", "nx"), np.broadcast_to((0.2 * y)[:, None], (2, 2, 3)).copy()),
        "xkm": (("nx",), x, {"units": "km"}), "ykm": (("ny",), y, {"units": "km"})},
        coords={"deptht": depth})
    ud.to_netcdf(tmp_path / "n.nc")
    out = od.read_current_netcdf(tmp_path / "n.nc", variables={
        "u": "vozocrtx", "v": "vomecrty", "x": "xkm", "y": "ykm", "depth": "deptht"})
    np.testing.assert_array_equal(out["zeta"], [0.0, 2000.0, 4000.0])  # x east -> zeta
    np.testing.assert_array_equal(out["xi"], [0.0, 1000.0])             # y north -> xi
    np.testing.assert_array_equal(out["eta"], [-15.0, -5.0])
    v = out["values"]
    assert v.shape == (1, 2, 3, 2, 3)
    np.testing.assert_allclose(v[0, 0, :, 0, 2], 0.001 * x)  # cm/s -> m/s, east -> index 2
    np.testing.assert_allclose(v[0, 0, 0, :, 0], 0.2 * y)    # north -> index 0


def test_netcdf_cm_per_s(tmp_path):
    ds = cmems()
    ds["uo"] = ds["uo"] * 100.0
    ds["uo"].attrs["units"] = "cm s-1"
    ds.to_netcdf(tmp_path / "cm.nc")
    check_grid(od.read_current_netcdf(tmp_path / "cm.nc"))


def test_netcdf_nan_needs_fill(tmp_path):
    ds = cmems()
    ds["vo"].loc[{"depth": 200.0}] = np.nan  # the seabed on the deepest level
    ds.to_netcdf(tmp_path / "nan.nc")
    with pytest.raises(EnvironmentInputError) as err:
        od.read_current_netcdf(tmp_path / "nan.nc")
    message = str(err.value)
    for word in ("'vo'", "18 of 72", "fill: 0.0", "nan.nc"):
        assert word in message, message
    out = od.read_current_netcdf(tmp_path / "nan.nc", fill=0.25)
    np.testing.assert_array_equal(out["values"][:, 0, :, :, 0], 0.25)  # deepest is eta[0]
    np.testing.assert_allclose(out["values"][:, 1:, :, :, 2],
                               od.read_current_netcdf(tmp_path / "nan.nc", fill=0.0)[
                                   "values"][:, 1:, :, :, 2])


@pytest.mark.parametrize("change, words", [
    (lambda ds: ds.drop_vars("vo"), ["no northward velocity", "uo", "latitude"]),
    (lambda ds: ds.assign(uo=ds["uo"].assign_attrs(units="knots")), ["'uo'", "'knots'"]),
    (lambda ds: ds.assign_coords(depth=("depth", [0.0, 10.0, 10.0, 200.0])),
     ["'depth'", "repeats", "10"]),
    (lambda ds: ds.assign_coords(latitude=("latitude", [43.0, 43.5, 43.25])),
     ["'latitude'", "not monotonic"]),
    (lambda ds: ds.assign(uo=ds["uo"] * 100), ["exceeds 20 m/s"]),
])
def test_netcdf_refusals(tmp_path, change, words):
    change(cmems()).to_netcdf(tmp_path / "bad.nc")
    with pytest.raises(EnvironmentInputError) as err:
        od.read_current_netcdf(tmp_path / "bad.nc")
    message = str(err.value)
    assert "bad.nc" in message and "\n" not in message
    for word in words:
        assert word in message, message


def test_netcdf_curvilinear_grid_refused(tmp_path):
    lat2, lon2 = np.meshgrid([40.0, 40.1, 40.2], [3.0, 3.1], indexing="ij")
    ds = xr.Dataset({"u": (("j", "i"), np.zeros((3, 2))), "v": (("j", "i"), np.zeros((3, 2)))},
                    coords={"nav_lat": (("j", "i"), lat2, {"standard_name": "latitude"}),
                            "nav_lon": (("j", "i"), lon2, {"standard_name": "longitude"})})
    ds.to_netcdf(tmp_path / "curv.nc")
    with pytest.raises(EnvironmentInputError, match="curvilinear grid is not supported"):
        od.read_current_netcdf(tmp_path / "curv.nc")


def test_netcdf_not_netcdf_and_unknown_variable(tmp_path):
    with pytest.raises(EnvironmentInputError, match="cannot read as NetCDF"):
        od.read_current_netcdf(write(tmp_path / "x.nc", "not a netcdf file"))
    cmems().to_netcdf(tmp_path / "c.nc")
    with pytest.raises(EnvironmentInputError, match=r"variables.u = 'water_u' is not in the file"):
        od.read_current_netcdf(tmp_path / "c.nc", variables={"u": "water_u"})


# ---------------------------------------------------------------------------- CSV tables
def test_profile_table_frame_columns(tmp_path):
    path = write(tmp_path / "p.csv", "# ADCP\ndepth [m], xi, eta, zeta (m/s)\n0,0.1,0,0.3\n"
                                     "\n50,0.2,-0.01,0.4\n20,0.15,0,0.35\n")
    depth, velocity = od.read_current_table(path, "profile")
    np.testing.assert_array_equal(depth, [0.0, 50.0, 20.0])
    np.testing.assert_array_equal(velocity, [[0.1, 0, 0.3], [0.2, -0.01, 0.4], [0.15, 0, 0.35]])


def test_profile_and_series_tables_east_north_up(tmp_path):
    path = write(tmp_path / "p.csv", "depth,east,north,up,quality\n0,0.3,0.1,0.01,1\n"
                                     "100,0.4,0.2,0.0,1\n")
    depth, velocity = od.read_current_table(path, "profile")
    np.testing.assert_array_equal(depth, [0.0, 100.0])
    np.testing.assert_array_equal(velocity, [[0.1, 0.01, 0.3], [0.2, 0.0, 0.4]])
    path = write(tmp_path / "s.csv", "time,north,east\n0,1,2\n60,-1,-2\n")
    time, velocity = od.read_current_table(path, "series")
    np.testing.assert_array_equal(time, [0.0, 60.0])
    np.testing.assert_array_equal(velocity, [[1, 0, 2], [-1, 0, -2]])


@pytest.mark.parametrize("kind, text, words", [
    ("profile", "depth,xi,eta,zeta\n0,0.1,0,x\n", ["line 2", "'zeta'", "'x'"]),
    ("profile", "depth,xi,eta,zeta\n0,0.1,0,0\n0,0.2,0,0\n", ["'depth'", "line 2 and line 3"]),
    ("profile", "depth,xi,eta\n0,0.1,0\n", ["needs columns xi, eta, zeta"]),
    ("profile", "depth,xi,eta,zeta,east,north\n0,0,0,0,0,0\n", ["not both"]),
    ("series", "time,xi,eta,zeta\n0,0,0,0\n10,0,0,0\n5,0,0,0\n", ["line 4", "times must increase"]),
    ("series", "depth,xi,eta,zeta\n0,0,0,0\n", ["column 'time'"]),
    ("series", "time,xi,eta,zeta\n0,30,0,0\n", ["line 2", "'xi'", "30"]),
    ("profile", "# only a comment\n", ["empty"]),
])
def test_table_errors_name_line_and_column(tmp_path, kind, text, words):
    path = write(tmp_path / "t.csv", text)
    with pytest.raises(EnvironmentInputError) as err:
        od.read_current_table(path, kind)
    message = str(err.value)
    assert str(path) in message
    for word in words:
        assert word in message, message


# ------------------------------------------------------------- through the environment file
def test_environment_current_profile_file(tmp_path):
    write(tmp_path / "prof.csv", "depth,east,north,up\n0,0.2,0.1,0\n100,0.6,-0.3,0.02\n")
    env = environment_from_mapping({"current": {"profile": {"file": "prof.csv"}}},
                                   source="env.yaml", base=tmp_path)
    # at 25 m: 3/4 of the surface row and 1/4 of the 100 m row
    np.testing.assert_allclose(env.current.at(0.0, 0.0, -25.0, 0.0),
                               [0.75 * 0.1 + 0.25 * -0.3, 0.25 * 0.02, 0.75 * 0.2 + 0.25 * 0.6])


def test_environment_current_netcdf_file(tmp_path):
    ds = cmems(w=True).rename({"uo": "cu", "vo": "cv"})
    ds["cv"].loc[{"depth": 200.0, "latitude": 43.5}] = np.nan
    ds.to_netcdf(tmp_path / "grid.nc")
    env = environment_from_mapping(
        {"current": {"netcdf": {"file": "grid.nc", "variables": {"u": "cu", "v": "cv"},
                                "fill": 0.0}}}, base=tmp_path)
    # inside the grid a field linear in t, depth, lat and lon is interpolated exactly
    t, depth, lat, lon = 5000.0, 30.0, 43.1, 5.2
    xi = (lat - 43.0) * M_PER_DEG
    zeta = (lon - 5.0) * M_PER_DEG * math.cos(math.radians(43.0))
    np.testing.assert_allclose(env.current.at(t, xi, -depth, zeta),
                               [north(t, depth, lat, lon), up(t, depth, lat, lon),
                                east(t, depth, lat, lon)], atol=1e-12)
    # the filled corner: north is 0 at the deepest, northernmost nodes
    assert env.current.at(0.0, 0.5 * M_PER_DEG, -200.0, 0.0)[0] == pytest.approx(0.0, abs=1e-12)


def test_environment_water_ctd_file(tmp_path):
    write(tmp_path / "ctd.csv", CAST)
    env = environment_from_mapping({"water": {"ctd": {"file": "ctd.csv", "latitude": 30.0,
                                                      "longitude": -40.0}}}, base=tmp_path)
    cast = od.read_ctd(tmp_path / "ctd.csv", latitude=30.0, longitude=-40.0)
    rho_200, rho_1000 = cast["rho"][1], cast["rho"][0]
    p_200, p_1000 = cast["pressure"][1], cast["pressure"][0]
    rho, p = env.water.at(-400.0)  # 1/4 of the way from 200 m to 1000 m
    assert rho == pytest.approx(0.75 * rho_200 + 0.25 * rho_1000, rel=1e-14)
    assert p == pytest.approx(0.75 * p_200 + 0.25 * p_1000, rel=1e-14)
    assert env.water.at(0.0)[0] == pytest.approx(cast["rho"][-1], rel=1e-14)


def test_netcdf_infinite_values_are_not_called_missing(tmp_path):
    ds = cmems()
    ds["uo"].loc[{"depth": 200.0}] = np.inf  # a corrupt level: no fill makes it a current
    ds.to_netcdf(tmp_path / "inf.nc")
    for fill in (None, 0.0):
        with pytest.raises(EnvironmentInputError) as err:
            od.read_current_netcdf(tmp_path / "inf.nc", fill=fill)
        message = str(err.value)
        for word in ("'uo'", "18 of 72", "infinite", "inf.nc"):
            assert word in message, message
        assert "NaN" not in message and "missing" not in message, message


@pytest.mark.parametrize("depth", ["-100", "1e9", "12000.5"])
def test_profile_depths_one_rule_for_csv_and_yaml(tmp_path, depth):
    """A depth outside [0, 12000] m is refused alike from a CSV table and from rows in YAML,
    each message naming where the depth is."""
    path = write(tmp_path / "p.csv", f"depth,xi,eta,zeta\n0,0.1,0,0\n{depth},0.2,0,0\n")
    with pytest.raises(EnvironmentInputError) as from_csv:
        od.read_current_table(path, "profile")
    with pytest.raises(EnvironmentInputError) as from_yaml:
        environment_from_mapping({"current": {"profile": [[0, 0.1, 0, 0],
                                                          [float(depth), 0.2, 0, 0]]}},
                                 "env.yaml")
    csv_message, yaml_message = str(from_csv.value), str(from_yaml.value)
    assert "line 3" in csv_message and str(path) in csv_message, csv_message
    assert "current.profile" in yaml_message and "row 2" in yaml_message, yaml_message
    rule = csv_message.split(": depth ", 1)[1]
    assert rule == yaml_message.split(": depth ", 1)[1], (csv_message, yaml_message)
    assert "is outside [0, 12000] m" in rule, rule


def test_profile_depth_given_twice_in_yaml(tmp_path):
    with pytest.raises(EnvironmentInputError, match=r"depth 5 m is given twice.*row 1.*row 3"):
        environment_from_mapping({"current": {"profile": [[5, 0.1, 0, 0], [0, 0, 0, 0],
                                                          [5, 0.2, 0, 0]]}}, "env.yaml")
