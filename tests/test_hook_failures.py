"""No step runs without its forces: an exception inside the hook's compiled force code, or a
state the force code cannot read, must not let MuJoCo step on with no hydrodynamics.

numba reports an exception raised inside a ``cfunc`` as "Exception ignored" and returns, so
MuJoCo carries on with whatever the call had added. The hook's application count then
falls (``hook.FAILED``), and every project step raises :class:`~petrel_mj.errors.HookError`.
"""
from __future__ import annotations

import mujoco
import numpy as np
import pytest

import petrel_mj
from petrel_mj import Simulation, load, tasks
from petrel_mj.engine import hook
from petrel_mj.environment import Current, Environment
from petrel_mj.errors import HookError, ParameterError
from petrel_mj.hydro.environment import E_G

HELIX = {"dB": 7.0, "dlp": 0.1, "delta_v": 0.7}

# numba reports the force code's exception as "Exception ignored", which pytest collects as
# an unraisable-exception warning: here the exception is what the tests provoke
pytestmark = pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")
KIND = mujoco.mjtState.mjSTATE_INTEGRATION


def _state(model, data):
    x = np.empty(mujoco.mj_stateSize(model, KIND))
    mujoco.mj_getState(model, data, x, KIND)
    return x


def _raising(sim: Simulation) -> None:
    """Make the hook's force code divide by zero in ``sim``'s model: the Froude-Krylov term
    of a current divides by the environment's g, a parameter the block holds (editable in
    place, outside the layout the check value covers)."""
    section, _sizes = hook.environment_section(sim.model)
    section[E_G] = 0.0


@pytest.fixture
def current_sim():
    env = Environment(current=Current.constant((0.1, 0.0, 0.0)))
    sim = Simulation(environment=env)
    sim.reset(HELIX)
    return sim


def test_a_raising_force_code_makes_the_step_raise_and_undoes_it(current_sim):
    sim = current_sim
    sim.step(5)  # the model flies with its forces
    _raising(sim)
    before = _state(sim.model, sim.data)
    with pytest.raises(HookError, match="raised an exception in 1 of its calls"):
        sim.step(1)
    np.testing.assert_array_equal(_state(sim.model, sim.data), before)  # no state kept
    with pytest.raises(HookError, match="raised an exception in 3 of its calls"):
        sim.step(3)


def test_a_raising_force_code_makes_run_and_stream_raise(current_sim):
    sim = current_sim
    _raising(sim)
    with pytest.raises(HookError, match="raised an exception"):
        sim.run(5.0, sample=1.0)
    with pytest.raises(HookError, match="raised an exception"):
        list(sim.stream(2.0, sample=1.0))


def test_a_raising_force_code_makes_the_rollout_raise(current_sim):
    sim = current_sim
    _raising(sim)
    full = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty(mujoco.mj_stateSize(sim.model, full))
    mujoco.mj_getState(sim.model, sim.data, state, full)
    with pytest.raises(HookError, match="raised an exception"):
        petrel_mj.engine.sim.rollout(sim.model, mujoco.MjData(sim.model), state[None, :],
                                     nstep=10)
    with pytest.raises(HookError, match="raised an exception"):
        petrel_mj.rollout([sim.model, sim.model], controls=HELIX, duration=2.0, threads=2)


def test_a_raising_force_code_makes_the_task_step_raise():
    env = tasks.load("transit", task_kwargs={"random": 0, "current": (0.1, 0.0, 0.0)})
    env.reset()
    action = np.zeros(env.action_spec().shape)
    env.step(action)  # healthy
    section, _sizes = hook.environment_section(env.physics.model.ptr)
    section[E_G] = 0.0
    with pytest.raises(HookError, match="raised an exception"):
        env.step(action)


def test_zero_gravity_is_refused_by_the_vehicle_schema():
    with pytest.raises(ParameterError, match="environment.g"):
        load().with_overrides({"environment.g": 0.0})


def test_a_zero_hull_quaternion_is_read_as_mujoco_reads_it():
    """MuJoCo's kinematics reads a zero quaternion as no rotation (mju_normalize4); the
    hook must apply the same forces as for the unit quaternion, not skip them."""
    sim = Simulation()
    sim.reset(HELIX, u0=0.3)
    qa = sim.index.hull_qpos
    identity = _state(sim.model, sim.data)
    sim.data.qpos[qa + 3:qa + 7] = 0.0
    applied = hook.applied_count(sim.model, sim.data)
    sim.step(1)
    assert hook.applied_count(sim.model, sim.data) > applied
    zeroed = sim.data.qvel.copy()
    mujoco.mj_setState(sim.model, sim.data, identity, KIND)
    sim.step(1)
    np.testing.assert_allclose(zeroed, sim.data.qvel, rtol=0, atol=1e-15)


# ------------------------------------------------------------------------- threads and copies
_SHARED_SIMULATION = """
import threading
import petrel_mj.engine.sim as simmod

sim = simmod.Simulation()
sim.reset({"dB": 7.0, "dlp": 0.1, "delta_v": 0.7})
inside, release, errors = threading.Event(), threading.Event(), []

def hold(self):
    inside.set()
    release.wait(60)

held = threading.Thread(target=simmod._exclusive(hold), args=(sim,))  # inside the Simulation
held.start()
inside.wait(60)
for call in (lambda: sim.step(10), lambda: sim.run(1.0), lambda: sim.reset(),
             lambda: sim.set_controls(dB=1.0), lambda: sim.render(16, 16)):
    try:
        call()
    except RuntimeError as err:
        errors.append(str(err))
release.set()
held.join()
sim.step(10)  # free again
print(len(errors), errors[0] if errors else "")
"""


def test_a_simulation_refuses_a_second_thread():
    """While one thread is inside a Simulation's step, a call from another thread raises
    RuntimeError naming the rule (run in a child: sharing an MjData would crash it)."""
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-c", _SHARED_SIMULATION], capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    count, message = out.stdout.strip().split(" ", 1)
    assert count == "5", out.stdout
    assert "in use by another thread" in message and "its own Simulation" in message


def test_threads_stepping_their_own_simulations_agree_with_one_thread():
    import threading

    results = {}

    def fly(key):
        sim = Simulation()
        results[key] = sim.run(5.0, sample=1.0)

    workers = [threading.Thread(target=fly, args=(k,)) for k in range(2)]
    for w in workers:
        w.start()
    for w in workers:
        w.join()
    np.testing.assert_array_equal(results[0], results[1])


def test_rollout_threads_are_capped():
    from petrel_mj.engine.batch import MAX_THREADS

    with pytest.raises(ValueError, match=f"threads must be at most {MAX_THREADS}.*got 1000"):
        petrel_mj.rollout([load()], controls=HELIX, duration=0.2, threads=1000)


def test_a_run_makes_no_more_thread_state_than_members():
    """threads=8 for one member makes one Rollout and one MjData, and the rows are those of
    a one-thread run: a thread with no member would only hold memory."""
    pool = petrel_mj.BatchRollout(threads=8)
    rows = pool.run([load()], controls=HELIX, duration=2.0, sample=1.0)
    assert len(pool._pools) == 1 and [len(d) for d in pool._datas.values()] == [1]
    two = pool.run([load(), load()], controls=HELIX, duration=2.0, sample=1.0)
    assert len(pool._pools) == 2 and [len(d) for d in pool._datas.values()] == [2]
    np.testing.assert_array_equal(two[0], rows[0])
    np.testing.assert_array_equal(two[1], rows[0])
    pool.close()
    with pytest.raises(RuntimeError, match="closed"):
        pool.run([load()], controls=HELIX, duration=1.0)


@pytest.mark.parametrize("task", ["helix_rudder", "transit"])
def test_a_deep_copied_task_steps_as_the_original(task):
    """A deep copy of an environment steps bit for bit as the original: the same positions
    (the propeller's angle included), observations and energy meter."""
    import copy

    env = tasks.load(task, task_kwargs={"random": 3})
    env.reset()
    action = np.full(env.action_spec().shape, 0.3)
    for _ in range(3):
        env.step(action)
    twin = copy.deepcopy(env)
    for _ in range(5):
        step, step_twin = env.step(action), twin.step(action)
        for key, value in step.observation.items():
            np.testing.assert_array_equal(step_twin.observation[key], value, err_msg=key)
        assert step_twin.reward == step.reward
    a, b = env.physics, twin.physics
    np.testing.assert_array_equal(b.data.qpos, a.data.qpos)
    np.testing.assert_array_equal(b.data.qvel, a.data.qvel)
    assert b.params.raw == a.params.raw and b.legacy_step is a.legacy_step is False
    if getattr(a, "meter", None) is not None:
        assert b.meter is not a.meter
        np.testing.assert_array_equal(b.meter.row(b.data), a.meter.row(a.data))


def test_a_physics_copy_steps_as_the_original():
    env = tasks.load("transit", task_kwargs={"random": 3})
    env.reset()
    env.step(np.full(env.action_spec().shape, 0.3))
    a = env.physics
    b = a.copy()
    assert b.legacy_step is a.legacy_step is False and b.meter is not a.meter
    for _ in range(20):
        a.step()
        b.step()
    np.testing.assert_array_equal(b.data.qpos, a.data.qpos)
    np.testing.assert_array_equal(b.meter.row(b.data), a.meter.row(a.data))
