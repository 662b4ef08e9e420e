"""The tasks' ``sensors`` option (tasks/sensors.py).

The sensor model is checked on a stub physics whose state the test sets (statistics of a
few hundred readings against the vehicle YAML's noise, bias and rate; DVL bottom lock at
``dvl_range``; GPS only at the surface), then on real task environments (the default mode
is the true state, bit for bit; one seed gives one observation sequence; the spec matches).
No expected number is copied from a run: tolerances are sampling tolerances of the YAML's
standard deviations.
"""
from __future__ import annotations

import math
import types

import numpy as np
import pytest

from petrel_mj import environment as penv
from petrel_mj import tasks
from petrel_mj.params import load as load_vehicle
from petrel_mj.tasks import sensors as S
from petrel_mj.tasks import suite

N = 400  # readings per statistic
SIGMAS = 5.0  # sampling tolerance of a mean, in standard errors


# ----------------------------------------------------------------------------- helpers
class StubPhysics:
    """The getters the sensors read, on a state the test sets (paper frames, SI)."""

    def __init__(self, position=(0.0, -10.0, 0.0), angles=(0.0, 0.0, 0.0),
                 nu=(0.0,) * 6, environment=None):
        self.data = types.SimpleNamespace(time=0.0)
        self.pos = np.array(position, float)
        self.angles = np.array(angles, float)
        self.nu = np.array(nu, float)
        if environment is not None:
            self.environment = environment

    def position(self):
        return self.pos.copy()

    def depth(self):
        return float(-self.pos[1])

    def cardan_angles(self):
        return self.angles.copy()

    def heading(self):
        return float(self.angles[2])

    def body_velocities(self):
        return self.nu.copy()


def _config(**changes):
    params = load_vehicle()
    if changes:
        params = params.with_overrides({f"sensors.{k}": v for k, v in changes.items()})
    return params.sensors


def _readings(config, physics, seed=0, n=N, dt=None, setup=None):
    """``n`` readings at steps of ``dt`` (default: slower than every rate, so each updates)."""
    random = np.random.RandomState(seed)
    sensors = S.NavigationSensors(config, random)
    dt = dt if dt is not None else 1.0 / min(config[k] for k in config if k.endswith("_rate"))
    out = []
    for i in range(n):
        physics.data.time = i * dt
        if setup is not None:
            setup(i, physics)
        out.append(sensors.read(physics, random))
    return sensors, out


def _stack(readings, key):
    return np.array([r[key] for r in readings])


def _check_std(samples, sigma):
    """The sample standard deviation of ``samples`` is ``sigma`` within 5 standard errors."""
    samples = np.asarray(samples, float)
    tol = SIGMAS * sigma / math.sqrt(2 * (samples.size - 1))
    assert abs(np.std(samples, ddof=1) - sigma) < tol, (np.std(samples, ddof=1), sigma)


def _check_mean(samples, mean, sigma):
    samples = np.asarray(samples, float)
    assert abs(np.mean(samples) - mean) < SIGMAS * sigma / math.sqrt(samples.size) + 1e-12


def _flat(observation):
    return np.concatenate([np.asarray(v, np.float64).ravel() for v in observation.values()])


def _episode(name, steps=30, **task_kwargs):
    env = tasks.load(name, task_kwargs=task_kwargs)
    ts = env.reset()
    record = [ts.observation]
    action = np.zeros(env.action_spec().shape)
    for _ in range(steps):
        if ts.last():
            break
        ts = env.step(action)
        record.append(ts.observation)
    return env, record


# --------------------------------------------------------------------- noise and biases
def test_depth_error_has_the_yaml_bias_and_noise():
    config = _config(depth_bias=0.3)  # the YAML's sensor is calibrated: give it a bias
    physics = StubPhysics(position=(0.0, -12.0, 0.0))
    _, readings = _readings(config, physics)
    error = _stack(readings, "depth")[:, 0] - 12.0
    _check_mean(error, config["depth_bias"], config["depth_noise"])
    _check_std(error, config["depth_noise"])
    # the depth bias is fixed: another seed has the same one
    _, other = _readings(config, physics, seed=7)
    _check_mean(_stack(other, "depth")[:, 0] - 12.0, config["depth_bias"], config["depth_noise"])


def test_heading_bias_is_constant_in_an_episode_and_drawn_per_seed():
    config = _config()
    psi = 0.4
    physics = StubPhysics(angles=(0.0, 0.0, psi))
    sensors, readings = _readings(config, physics, seed=3)
    h = _stack(readings, "heading")
    error = np.arctan2(h[:, 1], h[:, 0]) - psi
    _check_mean(error, sensors.heading_bias, config["attitude_noise"])
    _check_std(error - sensors.heading_bias, config["attitude_noise"])
    biases = [S.NavigationSensors(config, np.random.RandomState(seed)).heading_bias
              for seed in range(N)]
    assert len(set(biases)) == N
    _check_mean(biases, 0.0, config["heading_bias"])
    _check_std(biases, config["heading_bias"])


def test_attitude_and_rates_have_the_yaml_noise():
    config = _config()
    phi, theta = 0.1, -0.2
    p, q, r = 0.01, -0.02, 0.03
    physics = StubPhysics(angles=(phi, theta, 0.0), nu=(0.5, 0.0, 0.0, p, q, r))
    _, readings = _readings(config, physics)
    attitude = _stack(readings, "roll_pitch") - [phi, theta]
    rates = _stack(readings, "body_velocities")[:, 3:] - [p, q, r]
    for column in attitude.T:
        _check_mean(column, 0.0, config["attitude_noise"])
        _check_std(column, config["attitude_noise"])
    rate_noise = config["attitude_noise"] * config["ahrs_rate"]
    for column in rates.T:
        _check_mean(column, 0.0, rate_noise)
        _check_std(column, rate_noise)


def test_dvl_bottom_lock_has_the_episode_bias_and_the_yaml_noise():
    config = _config()
    env = penv.Environment(seabed_depth=20.0 + 0.5 * config["dvl_range"])
    nu = (0.8, -0.05, 0.02, 0.0, 0.0, 0.0)
    physics = StubPhysics(position=(0.0, -20.0, 0.0), nu=nu, environment=env)
    sensors, readings = _readings(config, physics, seed=5)
    assert np.all(_stack(readings, "dvl_lock") == 1.0)
    velocity = _stack(readings, "body_velocities")[:, :3] - nu[:3]
    for k in range(3):
        _check_mean(velocity[:, k], sensors.dvl_bias[k], config["dvl_noise"])
        _check_std(velocity[:, k] - sensors.dvl_bias[k], config["dvl_noise"])
    biases = np.array([S.NavigationSensors(config, np.random.RandomState(seed)).dvl_bias
                       for seed in range(N)])
    for column in biases.T:
        _check_std(column, config["dvl_bias"])


def test_gps_fix_has_the_yaml_noise():
    config = _config()
    physics = StubPhysics(position=(50.0, -0.1, -20.0))
    _, readings = _readings(config, physics)
    error = _stack(readings, "gps") - [50.0, -20.0]
    for column in error.T:
        _check_mean(column, 0.0, config["gps_noise"])
        _check_std(column, config["gps_noise"])


# --------------------------------------------------------------------------------- rates
@pytest.mark.parametrize("key, rate", [("depth", "depth_rate"), ("roll_pitch", "ahrs_rate"),
                                       ("gps", "gps_rate"), ("body_velocities", "dvl_rate")])
def test_readings_are_held_between_updates(key, rate):
    config = _config()
    period = 1.0 / config[rate]
    dt = period / 4  # four readings per update
    physics = StubPhysics(position=(0.0, -0.2, 0.0), nu=(0.5, 0, 0, 0.01, 0.01, 0.01))
    _, readings = _readings(config, physics, n=41, dt=dt)
    values = _stack(readings, key)
    if key == "body_velocities":
        values = values[:, :3]  # the DVL's; the rates are the AHRS's
    changed = [i for i in range(1, len(values)) if not np.array_equal(values[i], values[i - 1])]
    assert changed == list(range(4, 41, 4))  # every period, held in between


def test_a_control_step_slower_than_a_rate_updates_every_step():
    # depth_hold's control step is 0.2 s: the 10 Hz AHRS updates at every step, the 1 Hz
    # depth sensor every fifth
    config = load_vehicle().sensors
    env, record = _episode("depth_hold", steps=20, random=0, sensors="realistic")
    dt = env.control_timestep()
    assert dt > 1.0 / config["ahrs_rate"]
    roll = np.array([o["roll_pitch"][0] for o in record])
    assert np.all(np.diff(roll) != 0.0)
    depth = np.array([o["depth"][0] for o in record])
    every = round(1.0 / (config["depth_rate"] * dt))
    changed = [i for i in range(1, len(depth)) if depth[i] != depth[i - 1]]
    assert changed == list(range(every, len(depth), every))


# ------------------------------------------------------------------------ DVL and GPS
def test_dvl_locks_on_the_bottom_within_its_range():
    config = _config()
    seabed = 100.0
    reach = config["dvl_range"]
    current = penv.Current.constant([0.3, 0.0, -0.1])
    env = penv.Environment(current=current, seabed_depth=seabed)
    nu = (1.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    for depth, lock in [(seabed - reach - 1.0, 0.0), (seabed - reach, 1.0),
                        (seabed - reach + 1.0, 1.0), (seabed - reach - 1e-3, 0.0)]:
        physics = StubPhysics(position=(0.0, -depth, 0.0), nu=nu, environment=env)
        sensors, readings = _readings(config, physics, n=N)
        assert all(r["dvl_lock"][0] == lock for r in readings)
        altitude = _stack(readings, "altitude")[:, 0]
        velocity = _stack(readings, "body_velocities")[:, :3]
        if lock:  # over ground: the hull's velocity, the bias, the altitude
            np.testing.assert_allclose(altitude, seabed - depth)
            expected = np.array(nu[:3]) + sensors.dvl_bias
        else:  # through the water: minus the current in body axes (psi = 0: body = earth)
            assert np.all(altitude == reach)
            expected = np.array(nu[:3]) - current.at(0.0, 0.0, -depth, 0.0)
        for k in range(3):
            _check_mean(velocity[:, k], expected[k], config["dvl_noise"])


def test_water_track_rotates_the_current_into_body_axes():
    config = _config(dvl_noise=0.0)
    current = penv.Current.constant([0.3, 0.0, 0.0])
    psi = math.pi / 2  # heading psi points along (cos psi, -sin psi) in (xi, zeta)
    physics = StubPhysics(angles=(0.0, 0.0, psi), environment=penv.Environment(current=current))
    _, readings = _readings(config, physics, n=1)
    # the water flows along xi, the body's x points along -zeta: the flow is to port (body z < 0)
    np.testing.assert_allclose(readings[0]["body_velocities"][:3], [0.0, 0.0, -0.3], atol=1e-12)


def test_without_an_environment_the_dvl_tracks_still_water():
    config = _config(dvl_noise=0.0)
    physics = StubPhysics(nu=(0.7, 0.01, 0.0, 0.0, 0.0, 0.0))
    assert not hasattr(physics, "environment")
    _, readings = _readings(config, physics, n=1)
    assert readings[0]["dvl_lock"][0] == 0.0 and readings[0]["altitude"][0] == config["dvl_range"]
    np.testing.assert_array_equal(readings[0]["body_velocities"][:3], [0.7, 0.01, 0.0])


def test_gps_fixes_only_at_the_surface():
    config = _config()
    period = 1.0 / config["gps_rate"]
    dive_at, surface_at, n = 10, 30, 40
    surface, deep = S.SURFACE_DEPTH, S.SURFACE_DEPTH + 0.01

    def setup(i, physics):
        physics.pos[:] = (float(i), -(deep if dive_at <= i < surface_at else surface), 2.0 * i)

    physics = StubPhysics()
    _, readings = _readings(config, physics, n=n, dt=period, setup=setup)
    gps = _stack(readings, "gps")
    valid = _stack(readings, "gps_valid")[:, 0]
    age = _stack(readings, "gps_age")[:, 0]
    at_surface = np.array([not dive_at <= i < surface_at for i in range(n)])
    np.testing.assert_array_equal(valid, at_surface.astype(float))
    assert np.all(age[at_surface] == 0.0)
    # under water: the last fix held, its age growing by the time elapsed
    for i in range(dive_at, surface_at):
        np.testing.assert_array_equal(gps[i], gps[dive_at - 1])
        assert age[i] == pytest.approx((i - dive_at + 1) * period)
    # each surface reading a new fix, near the true (xi, zeta)
    errors = np.array([gps[i] - (i, 2.0 * i) for i in range(n) if at_surface[i]])
    assert len({tuple(g) for g in gps[at_surface]}) == at_surface.sum()
    assert np.all(np.abs(errors) < SIGMAS * config["gps_noise"])


def test_gps_before_the_first_fix_and_its_age_cap():
    config = _config()
    physics = StubPhysics(position=(5.0, -10.0, 5.0))
    random = np.random.RandomState(0)
    sensors = S.NavigationSensors(config, random)
    first = sensors.read(physics, random)
    np.testing.assert_array_equal(first["gps"], [0.0, 0.0])
    assert first["gps_valid"][0] == 0.0 and first["gps_age"][0] == S.GPS_AGE_CAP
    physics.pos[1] = -0.1
    physics.data.time = 1.0
    assert sensors.read(physics, random)["gps_valid"][0] == 1.0
    physics.pos[1] = -10.0
    physics.data.time = 1.0 + 2 * S.GPS_AGE_CAP
    assert sensors.read(physics, random)["gps_age"][0] == S.GPS_AGE_CAP


# ------------------------------------------------------------------- task environments
REALISTIC_KEYS = ("depth", "body_velocities", "roll_pitch", "heading", "actuators", "dvl_lock",
                  "altitude", "gps", "gps_valid", "gps_age")


@pytest.mark.parametrize("name", tasks.ALL)
def test_default_sensors_are_the_true_state(name):
    _, omitted = _episode(name, steps=10, random=2)
    env, explicit = _episode(name, steps=10, random=2, sensors="true")
    assert [list(o) for o in omitted] == [list(o) for o in explicit]
    for a, b in zip(omitted, explicit):
        assert np.array_equal(_flat(a), _flat(b))
    last = explicit[-1]
    physics = env.physics
    phi, theta, psi = physics.cardan_angles()
    assert not {"dvl_lock", "altitude", "gps", "gps_valid", "gps_age"} & set(last)
    assert np.array_equal(last["depth"], [physics.depth()])
    assert np.array_equal(last["body_velocities"], physics.body_velocities())
    assert np.array_equal(last["roll_pitch"], [phi, theta])
    assert np.array_equal(last["heading"], [math.cos(psi), math.sin(psi)])


@pytest.mark.parametrize("name", tasks.ALL)
def test_realistic_observations_match_their_spec(name):
    env = tasks.load(name, task_kwargs={"random": 0, "sensors": "realistic"})
    spec = env.observation_spec()
    assert tuple(spec)[:len(REALISTIC_KEYS)] == REALISTIC_KEYS
    true_spec = tasks.load(name, task_kwargs={"random": 0}).observation_spec()
    assert [k for k in spec if k not in REALISTIC_KEYS[5:]] == list(true_spec)
    for k, v in true_spec.items():
        assert spec[k].shape == v.shape
    ts = env.reset()
    for _ in range(3):
        assert list(ts.observation) == list(spec)
        for k, v in ts.observation.items():
            assert np.shape(v) == spec[k].shape and np.all(np.isfinite(v)), k
        ts = env.step(np.zeros(env.action_spec().shape))


def test_one_seed_gives_one_observation_sequence():
    _, a = _episode("helix_rudder", steps=30, random=4, sensors="realistic")
    _, b = _episode("helix_rudder", steps=30, random=4, sensors="realistic")
    _, c = _episode("helix_rudder", steps=30, random=5, sensors="realistic")
    assert all(np.array_equal(_flat(x), _flat(y)) for x, y in zip(a, b))
    assert not np.array_equal(_flat(a[-1]), _flat(c[-1]))


def test_heading_bias_holds_through_an_episode_and_differs_between_seeds():
    env = tasks.load("turning_circle", task_kwargs={"random": 0, "sensors": "realistic"})
    env.reset()
    bias = env.task._sensors.heading_bias
    for _ in range(5):
        env.step(np.zeros(env.action_spec().shape))
        assert env.task._sensors.heading_bias == bias
    env.reset()  # a new episode draws a new bias
    assert env.task._sensors.heading_bias != bias
    other = tasks.load("turning_circle", task_kwargs={"random": 1, "sensors": "realistic"})
    other.reset()
    assert other.task._sensors.heading_bias != bias


def test_observation_spec_mid_episode_changes_no_reading():
    def episode(ask_at):
        env = tasks.load("depth_hold", task_kwargs={"random": 1, "sensors": "realistic"})
        record = [env.reset().observation]
        for i in range(12):
            if i == ask_at:
                env.observation_spec()
            record.append(env.step(np.zeros(1)).observation)
        return record

    for a, b in zip(episode(None), episode(3)):
        assert np.array_equal(_flat(a), _flat(b))


# ------------------------------------------------------------------------------ options
@pytest.mark.parametrize("name", tasks.ALL)
def test_every_task_takes_the_sensors_option(name):
    assert tasks.task_options(name)["sensors"] == "true"
    with pytest.raises(ValueError, match=r"'sensors'.*'true', 'realistic'.*'noisy'"):
        tasks.load(name, task_kwargs={"sensors": "noisy"})
    with pytest.raises(ValueError, match="'sensors'"):
        suite.SUITE[name](sensors=True)


def test_task_classes_check_the_sensors_option():
    params = load_vehicle()
    assert suite.DepthHold(params).config["sensors"] == "true"
    with pytest.raises(ValueError, match="'sensors'"):
        suite.DepthHold(params, sensors="perfect")


def test_task_kwargs_check_the_sensors_option():
    assert tasks.check_task_kwargs("profile", {"sensors": "realistic"}) == {"sensors": "realistic"}
    assert tasks.check_task_kwargs("profile", {"sensors": True}) == {"sensors": "true"}  # YAML true
    with pytest.raises(ValueError, match="'sensors' must be one of true, realistic"):
        tasks.check_task_kwargs("profile", {"sensors": "noisy"})
    with pytest.raises(ValueError, match=r"\(options: bottom\).*sensors"):
        tasks.check_task_kwargs("profile", {"bad": 1})
