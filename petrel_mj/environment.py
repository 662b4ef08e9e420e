"""The ocean around the vehicle: currents, seawater density, the free surface.

An :class:`Environment` is what every command, task and study passes down to the model
builder (:func:`petrel_mj.engine.model.build_model`), which packs it (:meth:`Environment.pack`)
into the hook block; the hook and the reference solver then call the same pure functions,
:mod:`petrel_mj.hydro.environment`. The default, ``Environment()``, is the paper's still,
unbounded water of one density: the paper's replays run exactly as without it.

Frames and units: the paper's earth frame (xi, eta, zeta), eta up, zeta = xi x eta; a
current is the water's velocity in those axes, in m/s. Read from ocean data, xi is north
and zeta east (:mod:`petrel_mj.ocean_data`). Depth is -eta, in m. See
``docs/environment.md`` for the equations and for every key of an environment file
(:func:`load_environment`).
"""
from __future__ import annotations

import dataclasses
import hashlib
import math
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from petrel_mj.errors import EnvironmentInputError
from petrel_mj.hydro import environment as henv
from petrel_mj import ocean_data
from petrel_mj.ocean_data import MAX_CURRENT, MAX_DEPTH, check_profile_depths
from petrel_mj.yaml_input import InputError, load_file, one_line, quote


def _fail(source: str, message: str):
    raise EnvironmentInputError(one_line(f"{source}: {message}"))


def _axis(values, name: str, source: str) -> np.ndarray:
    a = np.asarray(values, dtype=float).reshape(-1)
    if a.size == 0:
        _fail(source, f"axis '{name}' is empty")
    if not np.all(np.isfinite(a)):
        _fail(source, f"axis '{name}' has values that are not finite")
    if a.size > 1 and not np.all(np.diff(a) > 0):
        k = int(np.argmin(np.diff(a) > 0))
        _fail(source, f"axis '{name}' must be strictly increasing, but {a[k]:g} is followed "
                      f"by {a[k + 1]:g}")
    return a


@dataclasses.dataclass(frozen=True, eq=False)
class Current:
    """A current on a grid: axes t (s), eta (m), zeta (m), xi (m), each strictly increasing
    (one value: constant along it), and ``values`` of shape (nt, neta, nzeta, nxi, 3), the
    components (xi, eta, zeta) in m/s. Interpolated multilinearly, held at the ends."""

    t: np.ndarray
    eta: np.ndarray
    zeta: np.ndarray
    xi: np.ndarray
    values: np.ndarray
    source: str = "current"

    def __post_init__(self):
        axes = [_axis(getattr(self, n), n, self.source) for n in ("t", "eta", "zeta", "xi")]
        for name, a in zip(("t", "eta", "zeta", "xi"), axes):
            object.__setattr__(self, name, a)
        shape = tuple(a.size for a in axes) + (3,)
        v = np.asarray(self.values, dtype=float)
        if v.size != math.prod(shape):
            _fail(self.source, f"values have shape {v.shape}, the axes need {shape} "
                               "(t, eta, zeta, xi, component)")
        v = v.reshape(shape)
        bad = ~np.isfinite(v)
        if bad.any():
            _fail(self.source, f"{int(bad.sum())} current values are not finite (NaN or inf)")
        if np.abs(v).max() > MAX_CURRENT:
            _fail(self.source, f"a current component of {np.abs(v).max():g} m/s exceeds "
                               f"{MAX_CURRENT:g} m/s")
        object.__setattr__(self, "values", np.ascontiguousarray(v))

    @classmethod
    def constant(cls, velocity, source: str = "constant current") -> "Current":
        """A uniform, steady current (xi, eta, zeta) in m/s."""
        v = np.asarray(velocity, dtype=float).reshape(-1)
        if v.size != 3:
            _fail(source, f"a current has 3 components (xi, eta, zeta) in m/s, got {v.size}")
        z = np.zeros(1)
        return cls(z, z, z, z, v.reshape(1, 1, 1, 1, 3), source=source)

    @classmethod
    def profile(cls, depth, velocity, source: str = "current profile") -> "Current":
        """A steady current that varies with depth: ``depth`` (m, positive down, any order,
        each in [0, MAX_DEPTH]) and ``velocity`` (n, 3), components (xi, eta, zeta) in m/s."""
        d = np.asarray(depth, dtype=float).reshape(-1)
        check_profile_depths(d, source, "depth", (f"[{k}]" for k in range(d.size)))
        v = np.asarray(velocity, dtype=float).reshape(d.size, 3)
        order = np.argsort(-d)  # eta = -depth, increasing
        z = np.zeros(1)
        return cls(z, -d[order], z, z, v[order].reshape(1, d.size, 1, 1, 3), source=source)

    @classmethod
    def series(cls, time, velocity, source: str = "current time series") -> "Current":
        """A uniform current that varies in time: ``time`` (s, increasing) and ``velocity``
        (n, 3), components (xi, eta, zeta) in m/s."""
        t = np.asarray(time, dtype=float).reshape(-1)
        v = np.asarray(velocity, dtype=float).reshape(t.size, 3)
        z = np.zeros(1)
        return cls(t, z, z, z, v.reshape(t.size, 1, 1, 1, 3), source=source)

    @property
    def sizes(self) -> tuple[int, int, int, int]:
        return self.t.size, self.eta.size, self.zeta.size, self.xi.size

    @property
    def steady(self) -> bool:
        return self.t.size == 1

    @property
    def uniform(self) -> bool:
        return self.eta.size == self.zeta.size == self.xi.size == 1

    def packed(self) -> np.ndarray:
        return np.concatenate([self.t, self.eta, self.zeta, self.xi, self.values.reshape(-1)])

    def at(self, t: float, xi: float, eta: float, zeta: float) -> np.ndarray:
        """The current (xi, eta, zeta) in m/s at time t and earth position (xi, eta, zeta)."""
        env = np.concatenate([np.zeros(henv.E_HEAD), self.packed()])
        return np.array(henv.current_at(env, *self.sizes, float(t), float(xi), float(eta),
                                        float(zeta))[:3])


@dataclasses.dataclass(frozen=True, eq=False)
class Water:
    """Seawater against height: ``eta`` (m, increasing, depth = -eta), density ``rho``
    (kg/m^3), gauge pressure ``pressure`` (Pa) and in-situ ``temperature`` (degC).
    Interpolated linearly, held at the ends."""

    eta: np.ndarray
    rho: np.ndarray
    pressure: np.ndarray
    temperature: np.ndarray
    source: str = "water"

    def __post_init__(self):
        eta = _axis(self.eta, "eta", self.source)
        object.__setattr__(self, "eta", eta)
        for name, (lo, hi) in (("rho", (500.0, 2000.0)), ("pressure", (-1e5, 2e8)),
                               ("temperature", (-5.0, 100.0))):
            a = np.asarray(getattr(self, name), dtype=float).reshape(-1)
            if a.size != eta.size:
                _fail(self.source, f"'{name}' has {a.size} values, the depths {eta.size}")
            if not np.all(np.isfinite(a)) or a.min() < lo or a.max() > hi:
                _fail(self.source, f"'{name}' must lie in [{lo:g}, {hi:g}], got "
                                   f"[{np.nanmin(a):g}, {np.nanmax(a):g}]")
            object.__setattr__(self, name, a)

    @classmethod
    def constant(cls, rho: float, g: float, temperature: float = 20.0,
                 source: str = "constant density") -> "Water":
        """One density everywhere; the pressure rho g depth (exact under linear interpolation)."""
        depth = np.array([MAX_DEPTH, 0.0])
        return cls(-depth, [rho, rho], rho * g * depth, [temperature] * 2, source=source)

    @classmethod
    def linear(cls, rho_surface: float, gradient: float, g: float, temperature: float = 20.0,
               max_depth: float = 2000.0, nodes: int = 401,
               source: str = "linear density") -> "Water":
        """Density rho_surface + gradient x depth (kg/m^3, gradient per m of depth) down to
        ``max_depth``, held below; the pressure integrated exactly at ``nodes`` depths."""
        depth = np.linspace(max_depth, 0.0, nodes)
        rho = rho_surface + gradient * depth
        pressure = g * (rho_surface * depth + 0.5 * gradient * depth ** 2)
        return cls(-depth, rho, pressure, np.full(nodes, temperature), source=source)

    def at(self, eta: float) -> tuple[float, float]:
        """(density kg/m^3, gauge pressure Pa) at height eta."""
        return (float(np.interp(eta, self.eta, self.rho)),
                float(np.interp(eta, self.eta, self.pressure)))


@dataclasses.dataclass(frozen=True, eq=False)
class Environment:
    """What surrounds the vehicle. ``current`` None: still water; ``water`` None: the
    vehicle file's density everywhere; ``surface``: the free surface at eta = 0 (off: the
    paper's unbounded water); ``seabed_depth`` (m): where a DVL finds the bottom."""

    current: Current | None = None
    water: Water | None = None
    surface: bool = False
    seabed_depth: float = math.inf

    def __post_init__(self):
        if not isinstance(self.surface, bool):
            raise EnvironmentInputError(f"environment: 'surface' must be true or false, got "
                                        f"{quote(self.surface)}")
        d = self.seabed_depth
        if isinstance(d, bool) or not isinstance(d, (int, float)) or not d > 0 or math.isnan(d):
            raise EnvironmentInputError(f"environment: 'seabed_depth' must be a positive "
                                        f"number of metres, got {quote(d)}")

    @property
    def still(self) -> bool:
        """True for the paper's water: no current, one density, no surface."""
        return self.current is None and self.water is None and not self.surface

    def with_(self, **changes) -> "Environment":
        return dataclasses.replace(self, **changes)

    def water_for(self, params) -> Water | None:
        """The water table the hook uses: this one, or the vehicle's density where the hull
        is compressible or expands with temperature (None if neither)."""
        if self.water is not None:
            return self.water
        hull = params.hull
        if hull["compressibility"] or hull["thermal_expansion"]:
            return Water.constant(params.rho, params.g, hull["reference_temperature"],
                                  source=f"{params.source}: environment.rho")
        return None

    def sizes(self, params) -> tuple[int, int, int, int, int]:
        nt, nz, ny, nx = self.current.sizes if self.current is not None else (0, 0, 0, 0)
        water = self.water_for(params)
        return nt, nz, ny, nx, (water.eta.size if water is not None else 0)

    def pack(self, params) -> np.ndarray:
        """The packed section of :mod:`petrel_mj.hydro.environment` for vehicle ``params``."""
        hull = params.hull
        water = self.water_for(params)
        flags = ((henv.ENV_CURRENT if self.current is not None else 0)
                 | (henv.ENV_WATER if water is not None else 0)
                 | (henv.ENV_SURFACE if self.surface else 0))
        head = np.zeros(henv.E_HEAD)
        head[henv.E_FLAGS] = flags
        head[henv.E_RADIUS] = hull["radius"]
        head[henv.E_HALF] = 0.5 * hull["length"]
        head[henv.E_RHO_REF] = params.rho
        head[henv.E_G] = params.g
        parts = [head]
        if self.current is not None:
            parts.append(self.current.packed())
        if water is not None:
            kappa, alpha = hull["compressibility"], hull["thermal_expansion"]
            t_ref = hull["reference_temperature"]
            factor = (1.0 - kappa * water.pressure) * (1.0 + alpha * (water.temperature - t_ref))
            parts += [water.eta, water.rho, factor, water.pressure]
        out = np.concatenate(parts)
        assert out.size == henv.section_size(*self.sizes(params))
        return out

    def digest(self) -> str:
        """A short hash of everything that changes the physics (the model cache's key)."""
        h = hashlib.sha1()
        h.update(repr((self.surface, self.seabed_depth)).encode())
        for part in (self.current, self.water):
            if part is None:
                h.update(b"-")
                continue
            for f in dataclasses.fields(part):
                value = getattr(part, f.name)
                if isinstance(value, np.ndarray):
                    h.update(np.ascontiguousarray(value).tobytes())
        return h.hexdigest()[:16]

    def __repr__(self) -> str:
        what = []
        if self.current is not None:
            what.append(f"current={self.current.source!r}")
        if self.water is not None:
            what.append(f"water={self.water.source!r}")
        if self.surface:
            what.append("surface=True")
        if math.isfinite(self.seabed_depth):
            what.append(f"seabed_depth={self.seabed_depth:g}")
        return f"Environment({', '.join(what)}{', ' if what else ''}digest={self.digest()})"


STILL = Environment()


# --------------------------------------------------------------------------- parsing
def parse_vector(text: str, what: str = "--current") -> np.ndarray:
    """'XI,ETA,ZETA' (m/s) as three floats; an error names the option and the text."""
    parts = [p.strip() for p in str(text).split(",")]
    try:
        v = np.array([float(p) for p in parts])
    except ValueError:
        raise EnvironmentInputError(f"{what}: expected XI,ETA,ZETA in m/s, got "
                                    f"{quote(text)}") from None
    if v.size != 3 or not np.all(np.isfinite(v)):
        raise EnvironmentInputError(f"{what}: expected three finite numbers XI,ETA,ZETA in "
                                    f"m/s, got {quote(text)}")
    return v


def _number(source, key, value, low=-math.inf, high=math.inf) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        _fail(source, f"'{key}': expected a finite number, got {quote(value)}")
    if not low <= value <= high:
        _fail(source, f"'{key}' = {value:g} is outside [{low:g}, {high:g}]")
    return float(value)


def _rows(source, key, value, columns: int) -> np.ndarray:
    if not isinstance(value, list) or not value or not all(
            isinstance(r, list) and len(r) == columns for r in value):
        _fail(source, f"'{key}': expected a list of rows of {columns} numbers")
    return np.array([[_number(source, key, x) for x in r] for r in value])


def _file(base: Path, source, key, value) -> Path:
    if not isinstance(value, str) or not value:
        _fail(source, f"'{key}': expected a file name, got {quote(value)}")
    path = Path(value)
    path = path if path.is_absolute() else base / path
    if not path.is_file():
        _fail(source, f"'{key}': no such file {str(path)!r}")
    return path


def _keys(source, where, body, allowed):
    if not isinstance(body, Mapping):
        _fail(source, f"'{where}': expected a mapping, got {quote(body)}")
    unknown = sorted(set(body) - set(allowed), key=str)
    if unknown:
        _fail(source, f"'{where}': unknown key {quote(unknown[0])} (expected one of "
                      f"{sorted(allowed)})")


def current_from_mapping(body: Mapping, source: str, base: Path, g: float = 9.81) -> Current:
    """The ``current`` key of an environment file (one of constant, profile, series, netcdf)."""
    _keys(source, "current", body, ("constant", "profile", "series", "netcdf"))
    if len(body) != 1:
        _fail(source, "'current': give exactly one of constant, profile, series, netcdf")
    (kind, value), = body.items()
    where = f"{source}: current.{kind}"
    if kind == "constant":
        if not isinstance(value, list) or len(value) != 3:
            _fail(source, f"'current.constant': expected [xi, eta, zeta] in m/s, got "
                          f"{quote(value)}")
        return Current.constant([_number(source, "current.constant", x) for x in value],
                                source=where)
    if kind in ("profile", "series"):
        if isinstance(value, Mapping):
            _keys(source, f"current.{kind}", value, ("file",))
            path = _file(base, source, f"current.{kind}.file", value.get("file"))
            axis, velocity = ocean_data.read_current_table(path, kind)
            make = Current.profile if kind == "profile" else Current.series
            return make(axis, velocity, source=f"{path}")
        rows = _rows(source, f"current.{kind}", value, 4)
        if kind == "profile":
            check_profile_depths(rows[:, 0], source, "'current.profile'",
                                 (f"row {k + 1}" for k in range(len(rows))))
        make = Current.profile if kind == "profile" else Current.series
        return make(rows[:, 0], rows[:, 1:], source=where)
    _keys(source, "current.netcdf", value, ("file", "variables", "fill"))
    path = _file(base, source, "current.netcdf.file", value.get("file"))
    variables = value.get("variables")
    if variables is not None:
        _keys(source, "current.netcdf.variables", variables,
              ocean_data.NETCDF_ROLES)
    fill = value.get("fill")
    if fill is not None:
        fill = _number(source, "current.netcdf.fill", fill, -MAX_CURRENT, MAX_CURRENT)
    grid = ocean_data.read_current_netcdf(path, variables=variables, fill=fill)
    return Current(grid["t"], grid["eta"], grid["zeta"], grid["xi"], grid["values"],
                   source=str(path))


def water_from_mapping(body: Mapping, source: str, base: Path, g: float = 9.81) -> Water:
    """The ``water`` key of an environment file (one of density, linear, ctd)."""
    _keys(source, "water", body, ("density", "linear", "ctd"))
    if len(body) != 1:
        _fail(source, "'water': give exactly one of density, linear, ctd")
    (kind, value), = body.items()
    where = f"{source}: water.{kind}"
    if kind == "density":
        return Water.constant(_number(source, "water.density", value, 500.0, 2000.0), g,
                              source=where)
    if kind == "linear":
        _keys(source, "water.linear", value, ("surface", "gradient", "max_depth"))
        return Water.linear(_number(source, "water.linear.surface", value.get("surface"),
                                    500.0, 2000.0),
                            _number(source, "water.linear.gradient", value.get("gradient", 0.0),
                                    -1.0, 1.0), g,
                            max_depth=_number(source, "water.linear.max_depth",
                                              value.get("max_depth", 2000.0), 1.0, MAX_DEPTH),
                            source=where)
    _keys(source, "water.ctd", value, ("file", "latitude", "longitude"))
    path = _file(base, source, "water.ctd.file", value.get("file"))
    lat = _number(source, "water.ctd.latitude", value.get("latitude", 0.0), -90.0, 90.0)
    lon = _number(source, "water.ctd.longitude", value.get("longitude", 0.0), -180.0, 360.0)
    cast = ocean_data.read_ctd(path, latitude=lat, longitude=lon)
    return Water(cast["eta"], cast["rho"], cast["pressure"], cast["temperature"],
                 source=str(path))


def environment_from_mapping(data: Any, source: str = "<environment>", base: Path | None = None,
                             g: float = 9.81) -> Environment:
    """An :class:`Environment` from a parsed environment file (keys: current, water,
    surface, seabed_depth); relative file names are read from ``base``."""
    base = Path(base) if base is not None else Path.cwd()
    if data is None:
        return Environment()
    _keys(source, "environment", data, ("current", "water", "surface", "seabed_depth"))
    current = data.get("current")
    water = data.get("water")
    surface = data.get("surface", False)
    if not isinstance(surface, bool):
        _fail(source, f"'surface': expected true or false, got {quote(surface)}")
    seabed = math.inf
    if "seabed_depth" in data:
        seabed = _number(source, "seabed_depth", data["seabed_depth"], 0.1, MAX_DEPTH)
    return Environment(
        current=current_from_mapping(current, source, base, g) if current is not None else None,
        water=water_from_mapping(water, source, base, g) if water is not None else None,
        surface=surface, seabed_depth=seabed)


def load_environment(path: str | Path, g: float = 9.81) -> Environment:
    """Read an environment YAML file (``docs/environment.md#the-environment-file``)."""
    path = Path(path)
    try:
        doc = load_file(path, "environment file")
    except InputError as exc:
        raise EnvironmentInputError(str(exc)) from None
    return environment_from_mapping(doc.data, source=str(path), base=path.parent, g=g)
