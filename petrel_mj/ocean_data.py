"""Readers of ocean data files: current grids (NetCDF), current tables and CTD casts (CSV).

Everything here returns plain numpy arrays in the project's frame and units;
:mod:`petrel_mj.environment` wraps them in its ``Current`` and ``Water``.

Frames and units: the paper's earth frame (xi, eta, zeta), eta up, zeta = xi x eta. Read
from ocean data, **xi is north, eta up and zeta east** (right-handed): an eastward velocity
is the zeta component, a northward one xi, an upward one eta. Depth (m, positive down) is
-eta. Velocities are in m/s, ordered (xi, eta, zeta); times in s; pressures in Pa (gauge,
i.e. sea pressure); densities in kg/m^3.

* :func:`read_current_netcdf`: a gridded current from an ocean model or a product
  (CMEMS ``uo``/``vo``, HYCOM ``water_u``/``water_v``, ROMS-like ``u``/``v`` on a
  regular grid, ...), found by role (:data:`NETCDF_ROLES`).
* :func:`read_current_table`: a current profile (against depth) or series (against time)
  from a CSV table.
* :func:`read_ctd`: a CTD cast (depth or pressure, in-situ temperature, practical
  salinity) turned into in-situ density with TEOS-10 (:mod:`gsw`).

Latitude and longitude become metres about the grid's south-west corner (its smallest
latitude ``lat0`` and longitude ``lon0``) with a local equirectangular projection on a
sphere of radius :data:`EARTH_RADIUS`: ``xi = R radians(lat - lat0)`` and
``zeta = R cos(radians(lat0)) radians(lon - lon0)`` (one degree of latitude is 111 195 m).
Every error is an :class:`~petrel_mj.errors.EnvironmentInputError` naming the file, the
variable or column (and line) and the value at fault.
"""
from __future__ import annotations

import csv
import io
import math
import os
import re
import stat
from pathlib import Path
from typing import TYPE_CHECKING, Mapping

import numpy as np

from petrel_mj.errors import EnvironmentInputError
from petrel_mj.yaml_input import number, one_line, quote

if TYPE_CHECKING:
    import xarray as xr

#: the roles a user may map to variable names (``variables: {u: uo, depth: deptht}``):
#: u eastward, v northward, w upward velocity; the coordinates time, depth, lat, lon (deg)
#: and x (east), y (north) in metres
NETCDF_ROLES = ("u", "v", "w", "time", "depth", "lat", "lon", "x", "y")

#: m: the radius of the sphere that turns degrees into metres (the mean Earth radius)
EARTH_RADIUS = 6_371_000.0
#: m/s: the largest current component accepted (the fastest ocean currents are about 3 m/s)
MAX_CURRENT = 20.0
#: m: the deepest water a file or table may describe (the deepest ocean is about 11 km)
MAX_DEPTH = 12_000.0
#: dbar: the largest sea pressure of a CTD row (about 12 000 m down)
MAX_PRESSURE = 13_000.0
#: grid points (t x depth x lat x lon) of the largest current grid read from NetCDF
MAX_GRID_POINTS = 4_000_000
#: bytes: the largest CSV table read
MAX_TABLE_BYTES = 64 << 20

# common names of each role, in order of preference (compared without case for coordinates)
_VELOCITY_NAMES = {
    "u": ("u", "uo", "water_u", "U", "uvel", "eastward_sea_water_velocity"),
    "v": ("v", "vo", "water_v", "V", "vvel", "northward_sea_water_velocity"),
    "w": ("w", "wo", "W", "upward_sea_water_velocity"),
}
_VELOCITY_STANDARD = {
    "u": "eastward_sea_water_velocity",
    "v": "northward_sea_water_velocity",
    "w": "upward_sea_water_velocity",
}
_COORD_NAMES = {
    "time": ("time", "t", "ocean_time"),
    "depth": ("depth", "z", "deptht", "depthu", "depthv", "depthw", "lev"),
    "lat": ("latitude", "lat"),
    "lon": ("longitude", "lon"),
    "x": ("x",),
    "y": ("y",),
}
#: vertical coordinates that are heights (positive up) whatever their attributes say
_HEIGHT_NAMES = ("elevation", "height", "altitude")
_VELOCITY_UNITS = {u: 1.0 for u in (
    "m/s", "m s-1", "m s**-1", "m s^-1", "meter second-1", "meters second-1",
    "metre second-1", "metres second-1", "m.s-1", "m.s**-1", "m/sec", "meter/second",
    "meters/second", "metre/second", "metres/second", "m sec-1", "ms-1")}
_VELOCITY_UNITS.update({u: 0.01 for u in (
    "cm/s", "cm s-1", "cm s**-1", "cm s^-1", "cm.s-1", "centimeter second-1",
    "centimeters second-1", "cm/sec", "centimeter/second", "centimeters/second")})
_LENGTH_UNITS = {u: 1.0 for u in ("m", "meter", "meters", "metre", "metres")}
_LENGTH_UNITS.update({u: 1000.0 for u in ("km", "kilometer", "kilometers", "kilometre",
                                           "kilometres")})
_SECOND_UNITS = ("s", "sec", "second", "seconds")


def _fail(where, message: str):
    raise EnvironmentInputError(one_line(f"{where}: {message}"))


def check_profile_depths(depth, source: str, what: str, places) -> np.ndarray:
    """The depths of a current profile (m, positive down), however given (rows of an
    environment file, a CSV table, ``Current.profile``): each in [0, :data:`MAX_DEPTH`],
    none given twice. ``what`` names the column or key, ``places`` each depth's place (a
    file line, a row); an error names both."""
    d = np.asarray(depth, dtype=float).reshape(-1)
    places = list(places)
    for value, place in zip(d, places):
        if not 0.0 <= value <= MAX_DEPTH:  # NaN too
            _fail(source, f"{what}, {place}: depth {number(value)} m is outside "
                          f"[0, {MAX_DEPTH:g}] m (depth is positive down)")
    order = np.argsort(d, kind="stable")
    same = np.flatnonzero(np.diff(d[order]) == 0)
    if same.size:
        a, b = sorted((int(order[same[0]]), int(order[same[0] + 1])))
        _fail(source, f"{what}: depth {number(d[a])} m is given twice, on {places[a]} and "
                      f"{places[b]}")
    return d


def _units(attrs) -> str | None:
    u = attrs.get("units")
    if u is None:
        return None
    return " ".join(str(u).strip().lower().split())


# ------------------------------------------------------------------------------- NetCDF
def _open(path: Path) -> xr.Dataset:
    import xarray as xr  # imported when a NetCDF file is read: it takes seconds

    try:
        return xr.open_dataset(path, decode_timedelta=True)
    except Exception as exc:  # noqa: BLE001 (any reader failure is the file's fault)
        _fail(path, f"cannot read as NetCDF: {type(exc).__name__}: {quote(str(exc), 300)}")


def _available(ds) -> str:
    names = sorted(str(n) for n in ds.variables)
    text = ", ".join(names[:40]) + (f", ... ({len(names)} in all)" if len(names) > 40 else "")
    return f"the file has: {text}" if names else "the file has no variables"


def _find_velocity(ds, path, role: str, variables: Mapping) -> str | None:
    if role in variables:
        name = variables[role]
        if name not in ds.variables:
            _fail(path, f"variables.{role} = {quote(name)} is not in the file; {_available(ds)}")
        return name
    for name in _VELOCITY_NAMES[role]:
        if name in ds.data_vars:
            return name
    for name, var in ds.data_vars.items():
        if str(var.attrs.get("standard_name", "")).strip() == _VELOCITY_STANDARD[role]:
            return str(name)
    if role == "w":
        return None
    names = ", ".join(_VELOCITY_NAMES[role])
    _fail(path, f"no {'eastward' if role == 'u' else 'northward'} velocity '{role}' found "
                f"(looked for {names} and standard_name {_VELOCITY_STANDARD[role]}; map "
                f"it with variables: {{{role}: NAME}}); {_available(ds)}")


def _coord_role(name: str, attrs) -> str | None:
    """The role of a coordinate variable by its name, then its CF attributes."""
    low = name.lower()
    if low in _HEIGHT_NAMES:
        return "depth"
    for role, names in _COORD_NAMES.items():
        if low in names:
            return role
    standard = str(attrs.get("standard_name", "")).strip().lower()
    units = _units(attrs) or ""
    axis = str(attrs.get("axis", "")).strip().upper()
    if standard == "time" or axis == "T":
        return "time"
    if standard in ("depth", "height", "altitude") or axis == "Z":
        return "depth"
    if standard == "latitude" or units in ("degrees_north", "degree_north", "degrees_n"):
        return "lat"
    if standard == "longitude" or units in ("degrees_east", "degree_east", "degrees_e"):
        return "lon"
    if standard in ("projection_y_coordinate", "grid_latitude") or axis == "Y":
        return "y"
    if standard in ("projection_x_coordinate", "grid_longitude") or axis == "X":
        return "x"
    return None


def _terrain_following(name: str, attrs) -> bool:
    standard = str(attrs.get("standard_name", "")).strip().lower()
    return name.lower() in ("s_rho", "s_w", "sigma") or standard.startswith(
        ("ocean_s_coordinate", "ocean_sigma", "ocean_double_sigma"))


def _classify_dims(ds, path, dims, variables: Mapping) -> dict:
    """{dim: (role, coordinate variable name or None)} for each dim of the velocity."""
    explicit = {}  # variable name -> role, for the coordinate roles the user mapped
    for role in ("time", "depth", "lat", "lon", "x", "y"):
        if role not in variables:
            continue
        name = variables[role]
        if name not in ds.variables:
            _fail(path, f"variables.{role} = {quote(name)} is not in the file; {_available(ds)}")
        var = ds.variables[name]
        if var.ndim > 1:
            _fail(path, f"variables.{role} = {quote(name)} has {var.ndim} dimensions "
                        f"{tuple(map(str, var.dims))}: a curvilinear grid is not supported, "
                        "regrid to 1-D latitude/longitude (or x/y) axes first")
        explicit[name] = role
    # a 2-D latitude or longitude: a curvilinear grid
    for name, var in ds.variables.items():
        role = explicit.get(str(name)) or _coord_role(str(name), var.attrs)
        if role in ("lat", "lon") and var.ndim > 1 and set(var.dims) <= set(dims):
            _fail(path, f"'{name}' is {var.ndim}-D {tuple(map(str, var.dims))}: a "
                        "curvilinear grid is not supported, regrid to 1-D latitude and "
                        "longitude axes first")
    out = {}
    for dim in dims:
        # the dimension's coordinate variable, or a 1-D variable along it
        candidates = [str(n) for n, v in ds.variables.items() if tuple(v.dims) == (dim,)]
        candidates.sort(key=lambda n: (n != dim, n))
        found = None
        for name in candidates:
            if name in explicit:
                found = (explicit[name], name)
                break
        if found is None:
            for name in candidates:
                var = ds.variables[name]
                if _terrain_following(name, var.attrs):
                    _fail(path, f"'{name}' is a terrain-following (s or sigma) vertical "
                                "coordinate, which is not supported: interpolate the "
                                "current to depth levels first")
                role = _coord_role(name, var.attrs)
                if role is not None and role not in explicit.values():
                    found = (role, name)
                    break
        if found is None:
            role = _coord_role(str(dim), {})
            if role is not None and role not in explicit.values():
                found = (role, None)
        if found is None:
            if ds.sizes[dim] == 1:
                out[dim] = (None, None)  # a dimension of one value: dropped
                continue
            _fail(path, f"dimension '{dim}' (size {ds.sizes[dim]}) of the velocity is not "
                        "time, depth, latitude, longitude, x or y; map its coordinate with "
                        f"variables: {{time|depth|lat|lon|x|y: NAME}}")
        out[dim] = found
    roles = [r for r, _ in out.values() if r is not None]
    for role in set(roles):
        if roles.count(role) > 1:
            which = [d for d, (r, _) in out.items() if r == role]
            _fail(path, f"dimensions {which} are both '{role}'; map the right coordinate "
                        f"with variables: {{{role}: NAME}}")
    if "lat" in roles and "y" in roles or "lon" in roles and "x" in roles:
        _fail(path, "the velocity has both degrees and metres along one horizontal axis "
                    f"({roles})")
    return out


def _monotonic(path, name: str, a: np.ndarray) -> bool:
    """True if strictly increasing, False if strictly decreasing; else an error."""
    if a.size < 2:
        return True
    d = np.diff(a)
    if np.all(d > 0):
        return True
    if np.all(d < 0):
        return False
    k = int(np.flatnonzero(d == 0)[0]) if np.any(d == 0) else int(
        np.flatnonzero(np.sign(d) != np.sign(d[0]))[0])
    what = "repeats" if d[k] == 0 else "is not monotonic"
    _fail(path, f"coordinate '{name}' {what}: value {k} is {quote(a[k].item())} and value "
                f"{k + 1} is {quote(a[k + 1].item())}")


def _time_seconds(path, name: str, var) -> np.ndarray:
    raw = np.asarray(var.values).reshape(-1)
    if raw.dtype.kind == "M":
        if np.any(np.isnat(raw)):
            _fail(path, f"coordinate '{name}' has missing times")
        return (raw - raw[0]) / np.timedelta64(1, "s")
    if raw.dtype.kind == "m":
        if np.any(np.isnat(raw)):
            _fail(path, f"coordinate '{name}' has missing times")
        return raw / np.timedelta64(1, "s")
    if raw.dtype.kind == "O":  # cftime dates (a calendar numpy does not know)
        try:
            return np.array([(x - raw[0]).total_seconds() for x in raw], dtype=float)
        except Exception:  # noqa: BLE001
            _fail(path, f"coordinate '{name}' holds values that are not times: "
                        f"{quote(raw[:3].tolist())}")
    if raw.dtype.kind not in "iuf":
        _fail(path, f"coordinate '{name}' is not numeric ({raw.dtype})")
    units = _units(var.attrs)
    if units is not None and units not in _SECOND_UNITS:
        _fail(path, f"coordinate '{name}' has units {quote(var.attrs['units'])}: expected "
                    "seconds or CF 'UNITS since DATE'")
    return raw.astype(float)


def _coordinate(ds, path, role: str, name: str | None, dim: str, size: int) -> tuple:
    """(values in the role's own unit, positive-up flag for depth)."""
    if name is None:
        if size == 1:
            return np.zeros(1), False
        _fail(path, f"dimension '{dim}' ({role}, size {size}) has no coordinate variable")
    var = ds.variables[name]
    if role == "time":
        values = _time_seconds(path, name, var)
    else:
        values = np.asarray(var.values).reshape(-1)
        if values.dtype.kind not in "iuf":
            _fail(path, f"coordinate '{name}' is not numeric ({values.dtype})")
        values = values.astype(float)
    if not np.all(np.isfinite(values)):
        _fail(path, f"coordinate '{name}' has values that are not finite")
    units = _units(var.attrs)
    up = False
    if role in ("depth", "x", "y") and units is not None:
        if units not in _LENGTH_UNITS:
            _fail(path, f"coordinate '{name}' has units {quote(var.attrs['units'])}: "
                        "expected m (or km)")
        values = values * _LENGTH_UNITS[units]
    if role == "depth":
        positive = str(var.attrs.get("positive", "")).strip().lower()
        standard = str(var.attrs.get("standard_name", "")).strip().lower()
        up = (positive == "up" or name.lower() in _HEIGHT_NAMES
              or standard in ("height", "altitude"))
        depth = -values if up else values
        if depth.min() < -10.0 or depth.max() > MAX_DEPTH:
            _fail(path, f"coordinate '{name}' spans depths [{depth.min():g}, {depth.max():g}] m,"
                        f" outside [-10, {MAX_DEPTH:g}] m (is its 'positive' attribute right?)")
    if role in ("lat", "lon") and units is not None and not units.startswith("degree"):
        _fail(path, f"coordinate '{name}' has units {quote(var.attrs['units'])}: expected "
                    "degrees")
    if role == "lat" and (values.min() < -90.0 or values.max() > 90.0):
        _fail(path, f"coordinate '{name}' spans [{values.min():g}, {values.max():g}] degrees, "
                    "outside [-90, 90]")
    if role == "lon":
        if values.min() < -360.0 or values.max() > 360.0:
            _fail(path, f"coordinate '{name}' spans [{values.min():g}, {values.max():g}] "
                        "degrees, outside [-360, 360]")
        d = np.diff(values)
        if values.size > 2 and not (np.all(d > 0) or np.all(d < 0)):
            wrapped = np.mod(values, 360.0)  # a grid across the antimeridian
            dw = np.diff(wrapped)
            if np.all(dw > 0) or np.all(dw < 0):
                values = wrapped
    return values, up


def _scalar_latitude(ds) -> float | None:
    for name, var in ds.variables.items():
        if _coord_role(str(name), var.attrs) == "lat" and var.size == 1:
            value = float(np.asarray(var.values).reshape(-1)[0])
            if math.isfinite(value) and -90.0 <= value <= 90.0:
                return value
    return None


def read_current_netcdf(path, *, variables: Mapping | None = None,
                        fill: float | None = None) -> dict:
    """A gridded current from a NetCDF file (NetCDF4/HDF5 or NetCDF3).

    Variables are found by role (:data:`NETCDF_ROLES`): ``variables`` maps a role to a
    name; without it the common names of ocean models are tried (u: u, uo, water_u, U,
    uvel or standard_name eastward_sea_water_velocity; v likewise northward; w upward,
    zeros if absent) and coordinates by name or CF attributes (standard_name, axis, units).
    The velocity's dimensions may come in any order; a missing one (a depth-only profile,
    a steady field) becomes an axis of the one value 0.

    ``fill``: the value (m/s) that replaces NaN (land and seabed masks, ``_FillValue``);
    None refuses a file with NaN.

    Returns ``{"t", "eta", "zeta", "xi", "values"}``: t in s from the first time (``[0.]``
    without time), eta = -depth in m, zeta east and xi north in m (from degrees about the
    south-west corner, see the module's doc), each strictly increasing, and ``values`` of
    shape (nt, neta, nzeta, nxi, 3), the components (xi, eta, zeta) = (north, up, east)
    in m/s, float64.
    """
    path = Path(path)
    variables = dict(variables or {})
    for role, name in variables.items():
        if role not in NETCDF_ROLES:
            _fail(path, f"unknown role {quote(role)} in variables (expected one of "
                        f"{list(NETCDF_ROLES)})")
        if not isinstance(name, str) or not name:
            _fail(path, f"variables.{role}: expected a variable name, got {quote(name)}")
    if fill is not None:
        if isinstance(fill, bool) or not isinstance(fill, (int, float)) or not math.isfinite(
                fill) or abs(fill) > MAX_CURRENT:
            _fail(path, f"fill must be a finite number of m/s within +-{MAX_CURRENT:g}, got "
                        f"{quote(fill)}")
    ds = _open(path)
    try:
        return _read_grid(ds, path, variables, fill)
    finally:
        ds.close()


def _grid_place(dims, mask: np.ndarray) -> str:
    """Where the first true value of ``mask`` lies, as ``dim=index`` of the file's dims."""
    index = np.unravel_index(int(np.flatnonzero(mask)[0]), mask.shape)
    return ", ".join(f"{d}={int(i)}" for d, i in zip(dims, index))


def _read_grid(ds, path: Path, variables: dict, fill) -> dict:
    names = {role: _find_velocity(ds, path, role, variables) for role in ("u", "v", "w")}
    u = ds.variables[names["u"]]
    dims = tuple(str(d) for d in u.dims)
    if len(set(dims)) != len(dims):
        _fail(path, f"'{names['u']}' repeats a dimension: {dims}")
    for role in ("v", "w"):
        if names[role] is not None:
            other = tuple(str(d) for d in ds.variables[names[role]].dims)
            if sorted(other) != sorted(dims):
                _fail(path, f"'{names[role]}' has dimensions {other}, '{names['u']}' {dims}: "
                            "the components must share one grid")
    if u.ndim == 0:
        _fail(path, f"'{names['u']}' is a single value, not a field on a grid")
    roles = _classify_dims(ds, path, dims, variables)
    sizes = {d: int(ds.sizes[d]) for d in dims}
    points = math.prod(sizes.values())
    if points > MAX_GRID_POINTS:
        _fail(path, f"'{names['u']}' has {points} grid points {tuple(sizes.items())}, more "
                    f"than {MAX_GRID_POINTS}: cut the region, depths or times out first")

    # the axes, each in the file's order first
    by_role = {r: (d, n) for d, (r, n) in roles.items() if r is not None}
    axes, flips, up = {}, {}, False
    for role, (dim, name) in by_role.items():
        values, is_up = _coordinate(ds, path, role, name, dim, sizes[dim])
        flips[role] = not _monotonic(path, name or dim, values)
        axes[role] = values[::-1] if flips[role] else values
        if role == "depth":
            up = is_up

    # the velocity components, each (time, depth, east, north) = (t, eta, zeta, xi)
    def field(role: str) -> np.ndarray:
        if names[role] is None:
            return None
        var = ds.variables[names[role]]
        units = _units(var.attrs)
        scale = 1.0
        if units is not None:
            if units not in _VELOCITY_UNITS:
                _fail(path, f"'{names[role]}' has units {quote(var.attrs['units'])}: expected "
                            "m/s (m s-1) or cm/s")
            scale = _VELOCITY_UNITS[units]
        raw = np.asarray(var.transpose(*dims).values)
        if raw.dtype.kind not in "iuf":
            _fail(path, f"'{names[role]}' is not numeric ({raw.dtype})")
        a = raw.astype(np.float64) * scale
        infinite = np.isinf(a)  # not missing data: no fill stands in for it
        if infinite.any():
            _fail(path, f"'{names[role]}' has {int(infinite.sum())} of {a.size} values "
                        f"infinite (the first at {_grid_place(dims, infinite)}): not a "
                        "current; check the file")
        bad = np.isnan(a)
        if bad.any():
            if fill is None:
                _fail(path, f"'{names[role]}' has {int(bad.sum())} of {a.size} values NaN or "
                            "missing (land or seabed?): set current.netcdf.fill (e.g. "
                            "'fill: 0.0') to replace them")
            a[bad] = fill
        # flip decreasing axes, then order the dims (t, depth, east, north)
        for d, (r, _) in roles.items():
            if r is not None and flips[r]:
                a = np.flip(a, axis=dims.index(d))
        order = []
        for group in (("time",), ("depth",), ("lon", "x"), ("lat", "y")):
            hit = [d for d, (r, _) in roles.items() if r in group]
            order.append(dims.index(hit[0]) if hit else None)
        dropped = [dims.index(d) for d, (r, _) in roles.items() if r is None]
        a = np.squeeze(a, axis=tuple(dropped)) if dropped else a
        kept = [i for i in range(len(dims)) if i not in dropped]
        perm = [kept.index(i) for i in order if i is not None]
        a = np.transpose(a, perm)
        shape = [sizes[dims[i]] if i is not None else 1 for i in order]
        return a.reshape(shape)

    east, north = field("u"), field("v")
    upward = field("w")
    if upward is None:
        upward = np.zeros_like(east)
    values = np.stack([north, upward, east], axis=-1)
    big = np.abs(values).max()
    if big > MAX_CURRENT:
        _fail(path, f"a current component of {big:g} m/s exceeds {MAX_CURRENT:g} m/s "
                    "(are the units right?)")

    t = axes.get("time", np.zeros(1))
    t = t - t[0]
    if "depth" in axes:
        # ascending in the file's own sense: depth up (positive down) or height up
        eta = axes["depth"] if up else -axes["depth"]
        if not up:  # ascending depth is descending eta: reverse again
            eta = eta[::-1]
            values = values[:, ::-1]
    else:
        eta = np.zeros(1)
    lat0 = None
    if "lat" in axes:
        lat0 = axes["lat"][0]
        xi = EARTH_RADIUS * np.radians(axes["lat"] - lat0)
    else:
        xi = axes.get("y", np.zeros(1))
    if "lon" in axes:
        if lat0 is None:
            lat0 = _scalar_latitude(ds)
            if lat0 is None:
                _fail(path, "the velocity varies with longitude but the file gives no "
                            "latitude to turn degrees into metres")
        zeta = EARTH_RADIUS * math.cos(math.radians(lat0)) * np.radians(
            axes["lon"] - axes["lon"][0])
    else:
        zeta = axes.get("x", np.zeros(1))
    return {"t": np.ascontiguousarray(t, dtype=float), "eta": np.ascontiguousarray(eta, dtype=float) + 0.0,
            "zeta": np.ascontiguousarray(zeta, dtype=float),
            "xi": np.ascontiguousarray(xi, dtype=float),
            "values": np.ascontiguousarray(values, dtype=np.float64)}


# ---------------------------------------------------------------------------- CSV tables
_UNIT = re.compile(r"^(?P<name>[^\[\(]*?)\s*(?:[\[\(](?P<unit>[^\]\)]*)[\]\)])?\s*$")


def _read_table(path, what: str, units: Mapping[str, tuple]) -> tuple[dict, list]:
    """({column: index}, [(line number, [text, ...]), ...]) of a CSV table with a header.

    Lines that are blank or start with ``#`` are skipped. A header name may carry its unit
    in brackets (``depth [m]``, ``xi (m/s)``), which must be one of ``units[column]``.
    """
    path = Path(path)
    try:
        mode = os.stat(path).st_mode
        if not stat.S_ISREG(mode):
            _fail(path, f"cannot read {what}: not a regular file")
        if os.stat(path).st_size > MAX_TABLE_BYTES:
            _fail(path, f"{what} is larger than {MAX_TABLE_BYTES >> 20} MiB")
        text = path.read_text(encoding="utf-8-sig")
    except OSError as exc:
        _fail(path, f"cannot read {what}: {exc.strerror or exc}")
    except UnicodeDecodeError as exc:
        _fail(path, f"{what} is not UTF-8 text ({exc.reason} at byte {exc.start})")
    lines = [(k + 1, line) for k, line in enumerate(text.splitlines())
             if line.strip() and not line.lstrip().startswith("#")]
    if not lines:
        _fail(path, f"{what} is empty: expected a header line and rows of numbers")
    head_no, head = lines[0]
    delimiter = next((d for d in (",", "\t", ";") if d in head), None)

    def split(line: str) -> list[str]:
        if delimiter is None:
            return line.split()
        return [f.strip() for f in next(csv.reader(io.StringIO(line), delimiter=delimiter))]

    columns = {}
    for k, field in enumerate(split(head)):
        m = _UNIT.match(field)
        name = (m.group("name") if m else field).strip().lower()
        unit = m.group("unit") if m else None
        if name in columns:
            _fail(path, f"line {head_no}: column {quote(name)} is given twice")
        if unit is not None and name in units:
            u = " ".join(unit.strip().lower().split())
            if u not in units[name]:
                _fail(path, f"line {head_no}: column {quote(name)} is in {quote(unit)}, "
                            f"expected {units[name][0]}")
        columns[name] = k
    rows = [(no, split(line)) for no, line in lines[1:]]
    return columns, rows


def _numbers(path, columns: dict, rows: list, wanted: list[str], bounds: Mapping) -> np.ndarray:
    out = np.empty((len(rows), len(wanted)))
    for r, (no, fields) in enumerate(rows):
        if len(fields) != len(columns):
            _fail(path, f"line {no}: {len(fields)} fields, the header has {len(columns)}")
        for c, name in enumerate(wanted):
            text = fields[columns[name]]
            try:
                value = float(text)
            except ValueError:
                _fail(path, f"line {no}, column {quote(name)}: expected a number, got "
                            f"{quote(text)}")
            if not math.isfinite(value):
                _fail(path, f"line {no}, column {quote(name)}: {quote(text)} is not finite")
            lo, hi = bounds.get(name, (-math.inf, math.inf))
            if not lo <= value <= hi:
                _fail(path, f"line {no}, column {quote(name)}: {value:g} is outside "
                            f"[{lo:g}, {hi:g}]")
            out[r, c] = value
    return out


def _repeats(path, name: str, values: np.ndarray, rows: list):
    order = np.argsort(values, kind="stable")
    same = np.flatnonzero(np.diff(values[order]) == 0)
    if same.size:
        a, b = sorted((order[same[0]], order[same[0] + 1]))
        _fail(path, f"column {quote(name)}: {values[a]:g} is given twice, on lines "
                    f"{rows[a][0]} and {rows[b][0]}")


_M_S = ("m/s", "m s-1", "m s**-1", "m s^-1", "m.s-1")
_TABLE_UNITS = {"depth": ("m", "meter", "meters", "metre", "metres"),
                "time": ("s", "sec", "second", "seconds"),
                **{c: _M_S for c in ("xi", "eta", "zeta", "east", "north", "up")}}


def read_current_table(path, kind: str) -> tuple[np.ndarray, np.ndarray]:
    """A current against depth (``kind`` "profile") or time ("series") from a CSV table.

    The header names the columns: ``depth`` (m, positive down) or ``time`` (s), then the
    current in m/s as ``xi, eta, zeta`` (north, up, east) or ``east, north, up``; the
    vertical column (eta or up) may be left out (zero). Other columns are ignored. Lines
    starting with ``#`` are comments. Columns are separated by commas (or tabs, semicolons,
    blanks).

    Returns ``(axis, velocity)``: the depths (the file's order; none repeated) or times
    (strictly increasing), shape (n,), and the velocity (n, 3) in (xi, eta, zeta).
    """
    if kind not in ("profile", "series"):
        raise ValueError(f"kind must be 'profile' or 'series', got {kind!r}")
    path = Path(path)
    axis_name = "depth" if kind == "profile" else "time"
    columns, rows = _read_table(path, f"current {kind} table", _TABLE_UNITS)
    if axis_name not in columns:
        _fail(path, f"a current {kind} needs a column {quote(axis_name)}; the header has "
                    f"{list(columns)}")
    frame = {"xi", "zeta"} <= set(columns)
    geo = {"east", "north"} <= set(columns)
    if frame and geo:
        _fail(path, "give the current as xi, eta, zeta or as east, north, up, not both")
    if not frame and not geo:
        _fail(path, f"a current {kind} needs columns xi, eta, zeta (north, up, east) or east, "
                    f"north, up in m/s; the header has {list(columns)}")
    horizontal = ["xi", "zeta"] if frame else ["north", "east"]
    vertical = "eta" if frame else "up"
    wanted = [axis_name] + horizontal + ([vertical] if vertical in columns else [])
    if not rows:
        _fail(path, f"the current {kind} table has a header but no rows")
    bounds = {c: (-MAX_CURRENT, MAX_CURRENT) for c in wanted[1:]}
    data = _numbers(path, columns, rows, wanted, bounds)
    axis = data[:, 0]
    velocity = np.zeros((axis.size, 3))
    velocity[:, 0] = data[:, 1]  # xi = north
    velocity[:, 2] = data[:, 2]  # zeta = east
    if vertical in columns:
        velocity[:, 1] = data[:, 3]
    if kind == "profile":  # the rule of every profile's depths, as in an environment file
        check_profile_depths(axis, str(path), "column 'depth'", (f"line {no}" for no, _ in rows))
    else:
        d = np.diff(axis)
        if np.any(d <= 0):
            k = int(np.flatnonzero(d <= 0)[0])
            _fail(path, f"line {rows[k + 1][0]}, column 'time': {axis[k + 1]:g} s does not "
                        f"follow {axis[k]:g} s on line {rows[k][0]} (times must increase)")
    return axis, velocity


# ------------------------------------------------------------------------------------ CTD
_CTD_UNITS = {"depth": ("m", "meter", "meters", "metre", "metres"),
              "pressure": ("dbar", "decibar", "decibars"),
              "temperature": ("degc", "°c", "deg c", "c", "its-90", "degc its-90"),
              "salinity": ("psu", "pss-78", "1", "", "practical", "psu pss-78")}
_CTD_BOUNDS = {"salinity": (0.0, 42.0), "temperature": (-2.5, 40.0),
               "depth": (0.0, MAX_DEPTH), "pressure": (0.0, MAX_PRESSURE)}


def read_ctd(path, *, latitude: float = 0.0, longitude: float = 0.0) -> dict:
    """A CTD cast: seawater density, pressure and temperature against depth (TEOS-10).

    CSV columns (header required, ``#`` comments allowed, other columns ignored):
    ``depth`` (m, positive down) or ``pressure`` (dbar, sea pressure; used if both are
    given), ``temperature`` (in-situ, degC, ITS-90) and ``salinity`` (practical, PSS-78).
    With :mod:`gsw` at ``latitude``/``longitude`` (deg): p = p_from_z(-depth, lat) or
    z = z_from_p(p, lat); SA = SA_from_SP(SP, p, lon, lat); CT = CT_from_t(SA, t, p);
    rho = rho(SA, CT, p) (in-situ density).

    Returns ``{"eta", "rho", "pressure", "temperature"}``, sorted by eta increasing (the
    deepest row first): eta = z in m, rho in kg/m^3, the sea (gauge) pressure in Pa
    (p dbar x 1e4) and the in-situ temperature in degC.
    """
    path = Path(path)
    for name, value, lo, hi in (("latitude", latitude, -90.0, 90.0),
                                ("longitude", longitude, -360.0, 360.0)):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not lo <= value <= hi:
            _fail(path, f"{name} must be a number of degrees in [{lo:g}, {hi:g}], got "
                        f"{quote(value)}")
    columns, rows = _read_table(path, "CTD cast", _CTD_UNITS)
    vertical = "pressure" if "pressure" in columns else "depth"
    missing = [c for c in (vertical, "temperature", "salinity") if c not in columns]
    if missing:
        _fail(path, f"a CTD cast needs columns depth (m) or pressure (dbar), temperature "
                    f"(degC) and salinity (PSS-78); missing {missing}, the header has "
                    f"{list(columns)}")
    if not rows:
        _fail(path, "the CTD cast has a header but no rows")
    data = _numbers(path, columns, rows, [vertical, "temperature", "salinity"], _CTD_BOUNDS)
    import gsw  # TEOS-10, imported when a cast is read

    t, sp = data[:, 1], data[:, 2]
    lat, lon = float(latitude), float(longitude)
    if vertical == "depth":
        z = -data[:, 0]
        p = np.asarray(gsw.p_from_z(z, lat), dtype=float)
    else:
        p = data[:, 0]
        z = np.asarray(gsw.z_from_p(p, lat), dtype=float)
    _repeats(path, vertical, data[:, 0], rows)
    sa = np.asarray(gsw.SA_from_SP(sp, p, lon, lat), dtype=float)
    ct = np.asarray(gsw.CT_from_t(sa, t, p), dtype=float)
    rho = np.asarray(gsw.rho(sa, ct, p), dtype=float)
    bad = ~(np.isfinite(rho) & np.isfinite(z))
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        _fail(path, f"line {rows[k][0]}: TEOS-10 gives no density for salinity {sp[k]:g}, "
                    f"temperature {t[k]:g} degC at {p[k]:g} dbar")
    order = np.argsort(z, kind="stable")
    eta = z[order]
    if eta.size > 1 and np.any(np.diff(eta) <= 0):  # distinct pressures, same height: never
        _fail(path, "two rows have the same height")
    return {"eta": eta, "rho": rho[order], "pressure": p[order] * 1e4,
            "temperature": t[order].copy()}
