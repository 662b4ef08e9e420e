"""The transit task (tasks/transit.py) and its baseline (controllers.TransitBaseline).

Physics checks on short routes (one waypoint 150 m ahead along +x, so the cross-track error
is the plan-view y): the glide reaches it across a 0.1 m/s current, surfacing for fixes; the
crab angle keeps the track closer to the line than steering at the bearing; the energy only
rises and covers the hotel load; a head current faster than the glide stops the glider but
not the propeller; the glide makes more range per energy than the propeller in still water;
the vehicle stays between the free surface and the seabed; one seed, one episode; with
realistic sensors it navigates by GPS fixes and dead reckoning. Thresholds come from the
task's options, the vehicle file (hotel power, GPS noise) or the comparison itself, not
from a recorded run.
"""
from __future__ import annotations

import functools

import numpy as np
import pytest

from petrel_mj import cli, tasks
from petrel_mj.tasks import controllers, suite, transit
from petrel_mj.tasks.sensors import SURFACE_DEPTH

SHORT = ((150.0, 0.0),)  # one waypoint 150 m ahead along +x
CROSS = (0.0, 0.0, 0.1)  # zeta = 0.1 m/s: plan view -y, across the leg
HEAD = (-0.5, 0.0, 0.0)  # against the leg, faster than the glide (about 0.35 m/s)
STILL = (0.0, 0.0, 0.0)


def _env(seed=0, **options):
    return tasks.load("transit", task_kwargs={"random": seed, "waypoints": SHORT, **options})


def _run(env, seconds=None, **controller_options):
    """The baseline's episode: (controller, samples of t, xi, eta, zeta, energy after each step)."""
    controller = controllers.TransitBaseline(env, **controller_options)
    samples = []

    def probe(dt):
        p = env.physics
        samples.append((p.data.time, *p.position(), p.meter.energy))

    controllers.run_episode(env, controller, seconds=seconds, progress=probe)
    return controller, np.array(samples)


@functools.lru_cache(maxsize=None)
def _episode(mode="glide", current=CROSS, compensate=True, **options):
    env = _env(mode=mode, current=current, **options)
    controller, samples = _run(env, compensate=compensate)
    samples.setflags(write=False)
    return env, controller, samples


def _return(controller) -> float:
    return float(np.sum(controller.rewards))


# ---------------------------------------------------------------------------- registry
def test_registered_with_its_options_and_baseline():
    assert "transit" in tasks.ALL and "transit" in tasks.TAGS["hybrid"]
    assert "transit" in tasks.TAGS["ocean"]
    assert tasks.task_options("transit") == {**transit.Transit.defaults, "sensors": "true"}
    env = tasks.load("transit", task_kwargs={"random": 0})
    assert isinstance(controllers.baseline_for(env), controllers.TransitBaseline)
    assert env.task.actuated == tuple(tasks.suite.CONTROL_NAMES)
    # the time limit: the default route (launch, 400 m, then 500 m) at 0.3 m/s, x 1.5
    limit = (400.0 + 500.0) / transit.PLANNING_SPEED * transit.TIME_FACTOR
    assert env.task.time_limit == pytest.approx(limit)
    assert suite.episode_steps("transit") == round(limit / env.control_timestep())
    assert _env().task.time_limit == pytest.approx(150.0 / 0.3 * 1.5)


@pytest.mark.parametrize("options, message", [
    ({"mode": "sail"}, "mode"),
    ({"dive_depth": 120.0}, "dive_depth"),
    ({"waypoints": ((1.0, 2.0, 3.0),)}, "waypoints"),
    ({"current": (0.1, 0.2)}, "current"),
    ({"accept_radius": 0.0}, "accept_radius"),
])
def test_bad_options_are_refused(options, message):
    with pytest.raises(ValueError, match=message):
        tasks.load("transit", task_kwargs=options)


def test_cli_runs_the_baseline(capsys):
    assert cli.main(["run", "transit", "--seconds", "20", "--task-kwargs", "mode=hybrid"]) == 0
    out = capsys.readouterr().out
    assert "TransitBaseline" in out and "range_per_energy_m_per_kJ" in out


# ------------------------------------------------------------------------------ glide
def test_glide_reaches_a_close_waypoint_across_a_current():
    env, controller, samples = _episode()
    metrics = controller.metrics()
    steps = len(controller.actions)
    print(f"\ntransit glide, 150 m across 0.1 m/s: {metrics}")
    assert metrics["reached"] == 1 and env.task.reached
    assert steps < round(env.task.time_limit / env.control_timestep())  # terminated early
    end = np.array([samples[-1, 1], -samples[-1, 3]])
    assert np.linalg.norm(end - SHORT[0]) <= env.task.config["accept_radius"]
    assert metrics["distance_m"] == pytest.approx(150.0)
    # a saw-tooth: down to the dive depth, back up for a fix, propeller off throughout
    dive = env.task.config["dive_depth"]
    assert metrics["surfacings"] >= 2  # the launch's and at least one more
    assert 0.9 * dive <= metrics["max_depth_m"] <= dive + 1.0
    actions = np.array(controller.actions)
    assert np.all(actions[:, 3] == 0.0)
    assert actions[:, 0].min() < 0.0 < actions[:, 0].max()


def test_current_compensation_reduces_the_cross_track_drift():
    _, crab, with_crab = _episode()
    _, pursuit, without = _episode(compensate=False)
    assert pursuit.metrics()["reached"] == 1
    y_crab, y_pursuit = -with_crab[:, 3], -without[:, 3]  # plan view y = -zeta
    print(f"\nmax |cross-track|: {np.abs(y_crab).max():.1f} m crabbing, "
          f"{np.abs(y_pursuit).max():.1f} m at the bearing")
    assert np.abs(y_pursuit).max() > 2.0 * np.abs(y_crab).max()
    assert y_pursuit.min() < -np.abs(y_crab).max()  # pushed down-current (-y)
    assert crab.metrics()["max_cross_track_m"] < pursuit.metrics()["max_cross_track_m"]
    # the crab angle points the bow up-current (+y: left, positive)
    assert np.median(crab.crabs) < 0.0


def test_energy_rises_monotonically_and_covers_the_hotel_load():
    env, controller, samples = _episode()
    t, energy = samples[:, 0], samples[:, 4]
    hotel = env.task.params.power["hotel"]
    assert np.all(np.diff(energy) >= 0.0)
    assert np.all(energy > 0.99 * hotel * t)
    steps = np.diff(energy) / np.diff(t)
    assert np.all(steps >= 0.99 * hotel)
    # pumping oil out at depth costs more than the hotel load alone
    assert energy[-1] > hotel * t[-1] * 1.05
    assert controller.metrics()["energy_J"] == energy[-1]


def test_reward_pays_progress_per_energy():
    env, controller, _ = _episode()
    rewards = np.array(controller.rewards)
    assert np.all((0.0 <= rewards) & (rewards <= 1.0))
    dt = env.control_timestep()
    # each step pays at most its new progress over REWARD_SPEED dt: the sum is bounded
    assert rewards.sum() <= 150.0 / (transit.REWARD_SPEED * dt) + 1.0
    assert rewards.sum() > 0.0


# --------------------------------------------------------------------------- currents
def test_a_head_current_faster_than_the_glide_stops_it_but_not_the_propeller():
    env, glide, samples = _episode("glide", HEAD)
    _, thrust, _ = _episode("thrust", HEAD)
    _, hybrid, _ = _episode("hybrid", HEAD)
    g, th, hy = glide.metrics(), thrust.metrics(), hybrid.metrics()
    print(f"\nhead current 0.5 m/s: glide {g}\nthrust {th}\nhybrid {hy}")
    assert g["reached"] == 0 and g["time_s"] == pytest.approx(env.task.time_limit)
    assert g["distance_m"] < 0.0  # pushed back past the launch point
    assert samples[-1, 1] < 0.0
    assert th["reached"] == 1 and hy["reached"] == 1
    assert hy["propeller_time_s"] > 0.0
    assert _return(thrust) > _return(glide)


def test_in_still_water_the_glide_goes_further_per_energy():
    _, glide, _ = _episode("glide", STILL)
    _, thrust, _ = _episode("thrust", STILL)
    _, hybrid, _ = _episode("hybrid", STILL)
    g, th = glide.metrics(), thrust.metrics()
    print(f"\nstill water: glide {g}\nthrust {th}")
    assert g["reached"] == th["reached"] == 1
    assert th["time_s"] < g["time_s"]  # the propeller is faster
    assert g["range_per_energy_m_per_kJ"] > th["range_per_energy_m_per_kJ"]
    assert _return(glide) > _return(thrust)
    assert hybrid.metrics()["propeller_time_s"] == 0.0  # nothing to fight: it glides
    assert hybrid.metrics()["time_s"] == g["time_s"]


# ------------------------------------------------------------------ surface and seabed
def test_the_vehicle_stays_between_the_surface_and_the_seabed():
    for env, _, samples in (_episode(), _episode("thrust", CROSS), _episode("glide", HEAD)):
        eta = samples[:, 2]
        assert eta.max() <= 0.5
        assert (-eta).max() < env.task.config["seabed_depth"]
    # a seabed just under the dive depth: the climb is commanded early enough
    env, controller, samples = _episode(dive_depth=30.0, seabed_depth=33.0)
    assert not env.task.grounded and controller.metrics()["reached"] == 1
    assert (-samples[:, 2]).max() < 33.0


def test_a_buoyant_vehicle_floats_at_the_surface():
    env = _env(current=STILL)
    env.reset()
    action = np.zeros(6)
    action[0] = env.action_spec().maximum[0]  # full bladder, +7 N
    eta = []
    for _ in range(300):
        env.step(action)
        eta.append(env.physics.position()[1])
    eta = np.array(eta)
    assert eta.max() <= 0.5
    assert -eta[-60:].max() <= SURFACE_DEPTH  # afloat: the antenna is out
    assert env.step(action).observation["surfaced"][0] == 1.0


def test_the_episode_ends_at_the_seabed():
    env = _env(current=STILL, dive_depth=3.0, seabed_depth=5.0)
    ts = env.reset()
    action = env.action_spec().minimum.copy()  # heavy, mass forward, full astern: sinks
    action[3] = 0.0
    steps = 0
    while not ts.last():
        ts = env.step(action)
        steps += 1
    assert ts.discount == 0.0 and env.task.grounded and not env.task.reached
    assert env.physics.depth() >= 5.0
    assert steps < round(env.task.time_limit / env.control_timestep())


# -------------------------------------------------------------------------- determinism
def test_one_seed_gives_one_episode():
    def episode(seed):
        controller, samples = _run(_env(seed, current=CROSS), seconds=200.0)
        return samples, np.array(controller.rewards), np.array(controller.actions)

    a, b, c = episode(3), episode(3), episode(4)
    for x, y in zip(a, b):
        assert np.array_equal(x, y)
    assert not np.array_equal(a[0], c[0])


# ------------------------------------------------------------------- realistic sensors
def test_realistic_sensors_navigate_by_gps_fixes_and_dead_reckoning():
    env, controller, samples = _episode(sensors="realistic")
    metrics = controller.metrics()
    assert metrics["reached"] == 1
    navigation = env.task.navigation
    assert navigation.fixes >= 2
    # the depth-averaged current from the fixes (0.1 m/s toward -y): two fixes 3 m apart
    # in noise over a dive of some 300 s give about 0.014 m/s, the heading bias (0.02 rad
    # of 0.35 m/s) 0.007 m/s: within about 3 sigma
    assert navigation.current == pytest.approx([0.0, -0.1], abs=0.04)
    truth = np.array([samples[-1, 1], -samples[-1, 3]])
    gps = env.task.params.sensors["gps_noise"]
    assert np.linalg.norm(navigation.position - truth) < 5.0 * gps
    ts = env.task.get_observation(env.physics)
    assert ts["waypoint_distance"][0] == pytest.approx(
        np.linalg.norm(env.task.active_waypoint() - navigation.position))
    # same task observations as with true sensors, the sensor readings added
    true_keys = list(_env().observation_spec())
    assert [k for k in ts if k in true_keys] == true_keys


def test_realistic_thrust_goes_up_for_a_fix_when_dead_reckoning_drifts():
    """Under way at depth with no current estimate yet, a 0.3 m/s cross current carries the
    dead-reckoned position off the true one by more than the accept radius: the baseline
    surfaces for a fix where it thinks the waypoint is, and then finds it."""
    _, true, _ = _episode("thrust", (0.0, 0.0, 0.3))
    _, realistic, _ = _episode("thrust", (0.0, 0.0, 0.3), sensors="realistic")
    assert true.metrics()["reached"] == realistic.metrics()["reached"] == 1
    assert true.metrics()["surfacings"] == 1  # the launch only: it knows where it is
    assert realistic.metrics()["surfacings"] >= 2
    assert realistic.metrics()["time_s"] > true.metrics()["time_s"]
