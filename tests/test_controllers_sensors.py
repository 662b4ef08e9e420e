"""The baseline controllers (tasks/controllers.py) act on what the task's sensors give.

With ``sensors="realistic"`` a closed-loop baseline reads the noisy, biased, sampled
readings (the observation), so one seed flies other actions than with ``sensors="true"``;
a depth sensor with a bias moves the depth a baseline holds, and the depths where the
profile turns, by that bias; and every baseline still solves its task on the readings.
The open-loop baselines (the paper's held controls) read nothing and fly the same actions.
With ``sensors="true"`` a reading is the true state the Physics getters give.

Tolerances with realistic sensors (seed 0, the vehicle file's sensor section): the depth
held within 0.5 m after settling and B reached within the accept radius, as with the true
state; the helices' turning diameter within 2 % of the target (the true state: 0.1 %,
tests/test_tasks.py), the heading's noise and bias entering the turn-rate integral.
"""
from __future__ import annotations

import numpy as np
import pytest

import petrel_mj
from petrel_mj import tasks
from petrel_mj.tasks import controllers

SEED = 0
#: closed-loop baselines (task, its options): each reads the vehicle's state every step
CLOSED_LOOP = {
    "helix_rudder": {"target_diameter": 20.0},
    "helix_roll": {},
    "depth_hold": {},
    "waypoint": {},
    "mode_switch": {},
    "transit": {"waypoints": ((150.0, 0.0),), "mode": "thrust", "current": (0.0, 0.0, 0.1)},
}
#: baselines that hold the paper's controls: no reading enters their actions
OPEN_LOOP = {"pitch_step": {}, "turning_circle": {}}
DEPTH_BIAS = -2.0  # m: the depth sensor reads 2 m shallower than the vehicle is


def _episode(name, sensors, seconds=None, vehicle=None, **options):
    """The baseline's episode: (env, controller, true depth after each step)."""
    kwargs = {"random": SEED, "sensors": sensors, **options}
    if vehicle is not None:
        kwargs["vehicle"] = vehicle
    env = tasks.load(name, task_kwargs=kwargs)
    controller = controllers.baseline_for(env)
    depth = []
    controllers.run_episode(env, controller, seconds=seconds,
                            progress=lambda _dt: depth.append(env.physics.depth()))
    return env, controller, np.array(depth)


def _biased():
    return petrel_mj.load().with_overrides({"sensors.depth_bias": DEPTH_BIAS})


@pytest.mark.parametrize("name", ["depth_hold", "helix_rudder", "mode_switch"])
def test_with_true_sensors_a_reading_is_the_true_state(name):
    """sensors="true": what the baselines read from the observation is what the Physics
    getters give (the true-state baselines of the paper's figures fly as they did)."""
    env = tasks.load(name, task_kwargs={"random": SEED})
    rs = np.random.RandomState(0)
    spec = env.action_spec()
    timestep = env.reset()
    for _ in range(30):
        p = env.physics
        reading = controllers.Reading(timestep.observation)
        assert reading.depth == p.depth()
        np.testing.assert_array_equal(reading.nu, p.body_velocities())
        np.testing.assert_allclose(reading.angles, p.cardan_angles(), rtol=0, atol=1e-12)
        np.testing.assert_allclose(reading.earth_velocity(), p.earth_velocity(), rtol=0,
                                   atol=1e-12)
        np.testing.assert_allclose(reading.turn(), tasks.suite.TurnEstimator.instant(p),
                                   rtol=0, atol=1e-12)
        timestep = env.step(rs.uniform(spec.minimum, spec.maximum))


@pytest.mark.parametrize("name", sorted(CLOSED_LOOP))
def test_a_closed_loop_baseline_acts_on_the_readings(name):
    seconds = 200.0
    _, true, _ = _episode(name, "true", seconds, **CLOSED_LOOP[name])
    _, real, _ = _episode(name, "realistic", seconds, **CLOSED_LOOP[name])
    a, b = np.array(true.actions), np.array(real.actions)
    n = min(len(a), len(b))
    assert n >= 50
    assert np.max(np.abs(a[:n] - b[:n])) > 1e-3, name


@pytest.mark.parametrize("name", sorted(OPEN_LOOP))
def test_an_open_loop_baseline_reads_nothing(name):
    _, true, _ = _episode(name, "true", 60.0, **OPEN_LOOP[name])
    _, real, _ = _episode(name, "realistic", 60.0, **OPEN_LOOP[name])
    np.testing.assert_array_equal(np.array(true.actions), np.array(real.actions))


@pytest.mark.parametrize("name, target", [("depth_hold", "target_depth"),
                                          ("transit", "cruise_depth")])
def test_a_biased_depth_sensor_moves_the_held_depth_by_its_bias(name, target):
    options = {k: v for k, v in CLOSED_LOOP[name].items()}
    env, controller, depth = _episode(name, "realistic", vehicle=_biased(), **options)
    goal = (env.task.config[target] if target in env.task.config
            else controller.cruise_depth)
    held = depth[len(depth) // 2:]
    # the sensor's reading is held at the goal: the vehicle flies |bias| deeper
    assert np.median(held) == pytest.approx(goal - DEPTH_BIAS, abs=0.3), (name, goal)


def test_a_biased_depth_sensor_moves_the_profile_turns_by_its_bias():
    env, controller, _ = _episode("profile", "realistic", vehicle=_biased())
    bottom, surface = env.task.config["bottom"], env.task.config["surface"]
    kinds = [kind for _, _, kind in controller.turns]
    assert "bottom" in kinds and "surface" in kinds
    for _time, depth, kind in controller.turns:  # the true depth at each turn
        if kind == "bottom":  # the sensor reaches the bottom |bias| m below it
            assert bottom - DEPTH_BIAS - 0.3 <= depth <= bottom - DEPTH_BIAS + 1.0, depth
        else:
            assert depth > surface + 0.5 * abs(DEPTH_BIAS), depth


# ------------------------------------------------------- the tasks solved on the readings
def test_depth_hold_on_the_readings_stays_within_half_a_metre():
    env, controller, depth = _episode("depth_hold", "realistic")
    target = env.task.config["target_depth"]
    tail = depth[len(depth) // 2:]
    print(f"\ndepth_hold, realistic sensors: max |depth - {target} m| after settling "
          f"{np.max(np.abs(tail - target)):.3f} m")
    assert np.max(np.abs(tail - target)) < 0.5


def test_waypoint_on_the_readings_reaches_b():
    env, controller, _ = _episode("waypoint", "realistic")
    assert controller.navigation.time is not None  # it steered on dead reckoning
    metrics = controller.metrics()
    print(f"\nwaypoint, realistic sensors: {metrics}")
    assert metrics["time_s"] < env.task.time_limit  # ended at B, not at the time limit
    assert metrics["distance_to_b_m"] <= env.task.config["accept_radius"]


@pytest.mark.parametrize("name, options", [("helix_rudder", {"target_diameter": 20.0}),
                                           ("helix_roll", {})])
def test_a_helix_on_the_readings_reaches_its_target_diameter(name, options):
    env, controller, _ = _episode(name, "realistic", **options)
    estimate = controller.metrics()["turning_diameter_m"]
    print(f"\n{name}, realistic sensors: target {env.task.target_diameter:.2f} m, "
          f"flown {estimate:.2f} m")
    assert estimate == pytest.approx(env.task.target_diameter, rel=0.02)


def test_mode_switch_on_the_readings_completes_all_legs():
    env, controller, _ = _episode("mode_switch", "realistic")
    metrics = controller.metrics()
    assert metrics["legs_done"] == 3
    for key in ("glide_down_score", "thrust_leg_score", "glide_up_score"):
        assert metrics[key] > 0.5, key
