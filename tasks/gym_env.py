"""Gymnasium adapter: ``gymnasium.make("petrel_mj/HelixRudder-v0")`` after ``import petrel_mj.tasks``.

Conventions, as Gymnasium and stable-baselines3 expect them:

* **observations** are a ``gymnasium.spaces.Dict`` keyed by the dm_env observation names,
  one float64 ``Box`` each, with finite bounds where the quantity has them (heading cosine
  and sine, roll and pitch, the bladder command, turn estimates that are capped); for one
  flat vector wrap the environment in ``gymnasium.wrappers.FlattenObservation``;
* **actions** are scaled to [-1, 1]: component i maps linearly onto the task's physical
  range (Table I), ``physical = low + (a + 1) (high - low) / 2``, so -1 is the range's low
  end, +1 its high end and 0 its middle (:meth:`PetrelGymEnv.physical_action`). The dm_env
  tasks themselves keep physical units;
* an episode ends with ``truncated`` at the task's time limit (``spec.max_episode_steps``
  control steps) and with ``terminated`` where the task says so (waypoint reached);
* ``render_mode="rgb_array"`` renders the chase camera.
"""
from __future__ import annotations

import collections
import math

import gymnasium
import numpy as np
from gymnasium import spaces

from petrel_mj import tasks as _tasks
from petrel_mj.tasks.suite import episode_steps

NAMESPACE = "petrel_mj"


def gym_id(name: str) -> str:
    return f"{NAMESPACE}/{''.join(part.capitalize() for part in name.split('_'))}-v0"


def observation_bounds(env) -> dict:
    """``{name: (low, high)}`` of the observations of dm_env ``env`` that are bounded."""
    task = env.task
    bounds = {"heading": (-1.0, 1.0),
              "roll_pitch": ((-math.pi, -math.pi / 2), (math.pi, math.pi / 2))}
    low, high = env.physics.model.actuator("dB").ctrlrange  # the bladder's command is clipped
    bounds["actuators"] = ((low,) + (-np.inf,) * 5, (high,) + (np.inf,) * 5)
    estimator = getattr(task, "estimator", None)
    if estimator is not None:  # the turn estimates are capped (TurnEstimator)
        cap = estimator.cap
        bounds["turning_diameter"] = (0.0, cap)
        bounds["rise_per_turn"] = (-cap, cap)
    return bounds


def _space(spec, bound=None):
    low, high = (-np.inf, np.inf) if bound is None else bound
    low = np.broadcast_to(np.asarray(low, np.float64), spec.shape).copy()
    high = np.broadcast_to(np.asarray(high, np.float64), spec.shape).copy()
    return spaces.Box(low=low, high=high, shape=spec.shape, dtype=np.float64)


class PetrelGymEnv(gymnasium.Env):
    """A Gymnasium view of one PETREL dm-control task (see the module's conventions)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(self, task: str, task_kwargs=None, render_mode=None, width=320, height=240,
                 camera="chase", environment_kwargs=None):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.task_name = task
        self._task_kwargs = dict(task_kwargs or {})
        self._environment_kwargs = dict(environment_kwargs or {})  # e.g. a shorter time_limit
        self._env = self._load(self._task_kwargs)
        obs_spec = self._env.observation_spec()
        bounds = observation_bounds(self._env)
        self.observation_space = spaces.Dict(collections.OrderedDict(  # the dm_env's key order
            (k, _space(obs_spec[k], bounds.get(k))) for k in obs_spec))
        action = self._env.action_spec()
        self._low = np.asarray(action.minimum, np.float64)
        self._high = np.asarray(action.maximum, np.float64)
        self.action_space = spaces.Box(-1.0, 1.0, shape=action.shape, dtype=np.float32)
        self.render_mode = render_mode
        self._render = (width, height, camera)

    def _load(self, task_kwargs):
        return _tasks.load(self.task_name, task_kwargs=task_kwargs,
                           environment_kwargs=self._environment_kwargs)

    def physical_action(self, action) -> np.ndarray:
        """The task's action (Table I units) for a scaled action in [-1, 1] (clipped)."""
        a = np.clip(np.asarray(action, np.float64), -1.0, 1.0)
        return self._low + (a + 1.0) * 0.5 * (self._high - self._low)

    def scaled_action(self, physical) -> np.ndarray:
        """The inverse of :meth:`physical_action`: a physical action as [-1, 1] values."""
        span = self._high - self._low
        return (2.0 * (np.asarray(physical, np.float64) - self._low) / span - 1.0).astype(np.float32)

    def _observation(self, observation):
        out = collections.OrderedDict()
        for key, space in self.observation_space.spaces.items():
            value = np.asarray(observation[key], np.float64).reshape(space.shape)
            out[key] = np.clip(value, space.low, space.high)  # only rounding can pass a bound
        return out

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        if seed is not None:
            self._env = self._load({**self._task_kwargs, "random": seed})
        ts = self._env.reset()
        return self._observation(ts.observation), {}

    def step(self, action):
        ts = self._env.step(self.physical_action(action))
        terminated = ts.last() and ts.discount == 0.0
        truncated = ts.last() and not terminated
        return self._observation(ts.observation), float(ts.reward or 0.0), terminated, truncated, {}

    def render(self):
        if self.render_mode is None:
            gymnasium.logger.warn("render() called without a render_mode; use render_mode='rgb_array'")
            return None
        width, height, camera = self._render
        return self._env.physics.render(height=height, width=width, camera_id=camera)

    @property
    def dm_env(self):
        return self._env


def register_all():
    registry = gymnasium.envs.registry
    for name in _tasks.ALL:
        env_id = gym_id(name)
        if env_id not in registry:
            gymnasium.register(id=env_id, entry_point=PetrelGymEnv, kwargs={"task": name},
                               max_episode_steps=episode_steps(name))
