"""A task's own observations come from the same readings as its common ones.

With ``sensors="realistic"`` the readings of :class:`~petrel_mj.tasks.sensors.NavigationSensors`
are replaced by a doctored copy (depth, heading and body velocities offset): every
depth-, attitude-, heading-, velocity- and position-derived task observation must follow
the doctored readings (computed here from the observation's own common entries, the
position by a :class:`~petrel_mj.tasks.navigation.DeadReckoning` fed the same
observations), and a depth entry must move by exactly the depth offset against an
undoctored run of the same seed and actions. The rewards, which judge the episode on the
true state, must not move. With ``sensors="true"`` the same entries are the true state
the Physics getters give.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from petrel_mj import frames
from petrel_mj import tasks
from petrel_mj.tasks import controllers, navigation, suite, transit
from petrel_mj.tasks.sensors import NavigationSensors

SEED = 3
STEPS = 60
DEPTH_OFFSET = 2.0  # m added to the depth reading
HEADING_OFFSET = 0.3  # rad added to the heading reading
NU_OFFSET = np.array([0.2, 0.05, -0.1, 0.002, 0.01, 0.02])  # added to (u, v, w, p, q, r)
ATOL = 1e-12

#: every task and options that keep its episode short (the mode switch flies all its legs)
TASKS = {
    "pitch_step": {},
    "helix_roll": {},
    "helix_rudder": {},
    "turning_circle": {},
    "profile": {},
    "depth_hold": {},
    "waypoint": {},
    "mode_switch": {"glide_depth": 6.0, "leg_length": 20.0},
    "transit": {"waypoints": ((150.0, 0.0),), "current": (0.0, 0.0, 0.1)},
}
MODE_SWITCH_STEPS = 400


def _doctored_read(original):
    def read(self, physics, random):
        readings = original(self, physics, random)
        readings["depth"] = readings["depth"] + DEPTH_OFFSET
        c, s = readings["heading"]
        psi = math.atan2(s, c) + HEADING_OFFSET
        readings["heading"] = np.array([math.cos(psi), math.sin(psi)])
        readings["body_velocities"] = readings["body_velocities"] + NU_OFFSET
        return readings
    return read


def _action(task, rs, spec):
    if isinstance(task, suite.ModeSwitch):  # glide down, thrust, glide up
        return {0: np.array([-5.0, 0.05, 0.0, 0.0, 0.0, 0.0]),
                1: np.array([0.0, 0.0, 0.0, 10.0, 0.0, 0.0])}.get(
                    task.leg, np.array([5.0, -0.05, 0.0, 0.0, 0.0, 0.0]))
    return rs.uniform(spec.minimum, spec.maximum)


def _episode(name, sensors):
    """(env, observations, rewards, true-state values, (time s, task leg)) at each control
    step of a fixed action sequence; the true-state values are the Physics getters' and the
    task's true state, and the true state alone drives the time and the leg."""
    env = tasks.load(name, task_kwargs={"random": SEED, "sensors": sensors, **TASKS[name]})
    rs = np.random.RandomState(1)
    spec = env.action_spec()
    timestep = env.reset()
    observations, rewards, truth, states = [], [], [], []
    steps = MODE_SWITCH_STEPS if name == "mode_switch" else STEPS
    for _ in range(steps):
        observations.append({k: np.array(v, float) for k, v in timestep.observation.items()})
        truth.append(_true_entries(env.task, env.physics))
        states.append((float(env.physics.data.time), getattr(env.task, "leg", 0)))
        rewards.append(timestep.reward)
        if timestep.last():
            break
        timestep = env.step(_action(env.task, rs, spec))
    return env, observations, rewards, truth, states


def _true_entries(task, p):
    """The task-specific entries of the true state."""
    if isinstance(task, suite.PitchStep):
        return {"pitch_error": p.cardan_angles()[1] - task.target_pitch,
                "pitch_rate": p.body_velocities()[5]}
    if isinstance(task, suite._TurningTask):
        est = task.estimator
        return {"turn_rate": suite.TurnEstimator.instant(p)[0], "turning_diameter": est.diameter,
                "rise_per_turn": est.rise_per_turn,
                "diameter_error": (est.diameter - task.target_diameter) / task.target_diameter}
    if isinstance(task, suite.Profile):
        return {"vertical_speed": p.earth_velocity()[1],
                "depth_to_bottom": task.config["bottom"] - p.depth()}
    if isinstance(task, suite.DepthHold):
        return {"depth_error": p.depth() - task.config["target_depth"],
                "vertical_speed": p.earth_velocity()[1]}
    if isinstance(task, suite.Waypoint):
        e, to_b, leg = task.path_errors(p)
        err = leg - p.heading()
        return {"cross_track": e, "distance_to_b": to_b,
                "leg_heading_error": [math.cos(err), math.sin(err)]}
    if isinstance(task, suite.ModeSwitch):
        return {"leg_progress": task.leg_progress(p), "vertical_speed": p.earth_velocity()[1],
                "depth_error": p.depth() - task.config["glide_depth"]}
    if isinstance(task, transit.Transit):
        if task.reached:
            return {"leg": float(len(task.waypoints))}
        done = 1.0 - task._distance(p, task.leg) / task.leg_lengths[task.leg]
        return {"leg": task.leg + float(np.clip(done, 0.0, 1.0 - 1e-9))}
    raise AssertionError(type(task))


class _FromReadings:
    """The task-specific entries computed here from each observation's common entries."""

    def __init__(self, task):
        self.task = task
        self.navigation = navigation.DeadReckoning()
        tau = getattr(task, "estimator_tau", None)
        self.estimator = suite.TurnEstimator(tau=tau) if tau else None
        self.time = None
        self.leg_start = None

    def __call__(self, obs, t, leg):
        task = self.task
        depth = float(obs["depth"][0])
        roll, pitch = obs["roll_pitch"]
        c, s = obs["heading"]
        psi = math.atan2(s, c)
        nu = obs["body_velocities"]
        earth = frames.cardan_matrix(roll, pitch, psi) @ nu[:3]
        self.navigation.update(t, obs)
        position = self.navigation.position
        if isinstance(task, suite.PitchStep):
            return {"pitch_error": pitch - task.target_pitch, "pitch_rate": nu[5]}
        if isinstance(task, suite._TurningTask):
            psi_dot = frames.cardan_rates(roll, pitch, 0.0, nu[4], nu[5])[2]
            if self.time is not None:
                self.estimator.update_from(psi_dot, math.hypot(earth[0], earth[2]), earth[1],
                                           t - self.time)
            self.time = t
            est = self.estimator
            return {"turn_rate": psi_dot, "turning_diameter": est.diameter,
                    "rise_per_turn": est.rise_per_turn,
                    "diameter_error": (est.diameter - task.target_diameter) / task.target_diameter}
        if isinstance(task, suite.Profile):
            return {"vertical_speed": earth[1], "depth_to_bottom": task.config["bottom"] - depth}
        if isinstance(task, suite.DepthHold):
            return {"depth_error": depth - task.config["target_depth"], "vertical_speed": earth[1]}
        if isinstance(task, suite.Waypoint):
            e, to_b, angle = task.path_errors_at(position)
            err = angle - psi
            return {"cross_track": e, "distance_to_b": to_b,
                    "leg_heading_error": [math.cos(err), math.sin(err)]}
        if isinstance(task, suite.ModeSwitch):
            goal = task.config["glide_depth"]
            if leg >= 1 and self.leg_start is None:
                self.leg_start = position
            if leg == 0:
                frac = depth / goal
            elif leg == 1:
                frac = np.linalg.norm(position - self.leg_start) / task.config["leg_length"]
            else:
                frac = 1.0 - depth / goal
            return {"leg_progress": leg + float(np.clip(frac, 0.0, 1.0)),
                    "vertical_speed": earth[1], "depth_error": depth - goal}
        if isinstance(task, transit.Transit):
            to_go = np.linalg.norm(task.active_waypoint() - position)
            assert obs["waypoint_distance"][0] == pytest.approx(to_go, abs=ATOL)
            if task.reached:
                return {"leg": float(len(task.waypoints))}
            done = 1.0 - to_go / task.leg_lengths[task.leg]
            return {"leg": task.leg + float(np.clip(done, 0.0, 1.0 - 1e-9))}
        raise AssertionError(type(task))


def _assert_entries(obs, expected, where):
    for key, value in expected.items():
        np.testing.assert_allclose(obs[key], np.atleast_1d(value), rtol=0, atol=ATOL,
                                   err_msg=f"{where}: {key}")


@pytest.mark.parametrize("name", sorted(TASKS))
def test_true_sensors_give_the_true_state_in_every_task_entry(name):
    _, observations, _, truth, _ = _episode(name, "true")
    for i, (obs, true) in enumerate(zip(observations, truth)):
        _assert_entries(obs, true, f"{name} step {i}")


@pytest.mark.parametrize("name", sorted(TASKS))
def test_realistic_task_entries_follow_doctored_readings(name, monkeypatch):
    """Every task entry is the one of the doctored readings, a depth entry moves by the
    offset exactly, and the rewards (the true state) stay."""
    _, plain, plain_rewards, _, plain_states = _episode(name, "realistic")
    monkeypatch.setattr(NavigationSensors, "read", _doctored_read(NavigationSensors.read))
    env, observations, rewards, _, states = _episode(name, "realistic")
    assert states == plain_states and rewards == plain_rewards  # the judge: the true state
    source = _FromReadings(env.task)
    for i, (obs, before, (t, leg)) in enumerate(zip(observations, plain, states)):
        np.testing.assert_allclose(obs["depth"] - before["depth"], [DEPTH_OFFSET], atol=1e-12)
        _assert_entries(obs, source(obs, t, leg), f"{name} step {i}")
        for key, sign in (("depth_error", 1.0), ("depth_to_bottom", -1.0)):
            if key in obs:
                np.testing.assert_allclose(obs[key] - before[key], [sign * DEPTH_OFFSET],
                                           rtol=0, atol=1e-9, err_msg=f"{name} step {i}: {key}")
        if name == "waypoint":  # the heading offset turns the heading error back by it
            err = math.atan2(obs["leg_heading_error"][1], obs["leg_heading_error"][0])
            err0 = math.atan2(before["leg_heading_error"][1], before["leg_heading_error"][0])
            if i == 0:  # before any motion the dead-reckoned position is the same
                assert suite.wrap_angle(err - err0) == pytest.approx(-HEADING_OFFSET, abs=1e-9)


def test_the_mode_switch_episode_flies_every_leg():
    """The check above covers the three legs of the mode switch."""
    *_, states = _episode("mode_switch", "realistic")
    assert {leg for _t, leg in states} == {0, 1, 2}


def test_reading_is_importable_from_the_controllers():
    assert controllers.Reading is navigation.Reading
    assert transit.DeadReckoning is navigation.DeadReckoning
