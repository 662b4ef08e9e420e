"""Evaluation of designs, in this process, in a local process pool, or on a Ray cluster.

Every backend calls the same :func:`evaluate_many` with the same plain-data payload, so a
design gives bitwise the same numbers wherever it runs. A task is one design, or, in a study
with MuJoCo ``simulate`` scenarios, :data:`DESIGN_BATCH` designs whose runs go through one
batched rollout (:data:`petrel_mj.studies.metrics.BATCH_RUNNERS`: the same rows as one run a
design, so the same numbers however the designs are grouped). Workers run single-threaded
(OMP/BLAS thread counts 1, rollouts on one thread). The parent consumes results as they
finish; at most ``2 x workers`` tasks are in flight, so a killed study loses little work.
Local workers exit when the study process dies, however it dies (SIGKILL included): see
:func:`_exit_with_parent`.
"""
from __future__ import annotations

import contextlib
import copy
import ctypes
import itertools
import math
import os
import signal
import socket
import sys
import threading
import time

import numpy as np

from petrel_mj.errors import ParameterError
from petrel_mj.params import from_dict
from petrel_mj.studies import metrics as M
from petrel_mj.studies.spec import StudyError

THREAD_ENV = {k: "1" for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                                "NUMEXPR_NUM_THREADS", "NUMBA_NUM_THREADS", "VECLIB_MAXIMUM_THREADS")}
BACKENDS = ("local", "ray", "serial")
#: times Ray runs a task again after its worker died (system failures only)
RAY_RETRIES = 3
#: designs per task in a study with batched scenarios (MuJoCo ``simulate``); else 1
DESIGN_BATCH = 16


def design_seed(study_seed: int, design_id: int) -> int:
    """A per-design seed (task episodes), from the study seed and the design id only."""
    return int(np.random.SeedSequence([int(study_seed), int(design_id)]).generate_state(1)[0] & 0x7FFFFFFF)


class Evaluator:
    """Evaluates designs of one study payload (see :meth:`Study.payload`)."""

    def __init__(self, payload: dict, threads: int = 1):
        self.payload = payload
        self.threads = threads
        self.base = from_dict(payload["vehicle"], source=payload["vehicle_source"])
        self.by_scenario: dict[str, list] = {}
        for column, scen, metric in payload["metrics"]:
            self.by_scenario.setdefault(scen, []).append((column, metric))
        self.batched = [scen for scen in self.by_scenario
                        if payload["scenarios"][scen]["kind"] in M.BATCH_RUNNERS]

    def batch_size(self) -> int:
        """Designs per task: :data:`DESIGN_BATCH` if a scenario runs batched, else 1."""
        return DESIGN_BATCH if self.batched else 1

    def _prepare(self, values: dict):
        """(params or the vehicle's error, power, scenario settings of the design)."""
        p = self.payload
        vehicle, scenario, power = {}, {}, dict(p["power"]) if p["power"] else None
        for name, targets in p["variables"]:
            for kind, path, factor in targets:
                x = values[name] if factor == 1.0 else factor * values[name]
                if kind == "vehicle":
                    vehicle[".".join(path)] = float(x)
                elif kind == "power":
                    power[path[0]] = float(x)
                else:
                    scenario.setdefault(path[0], []).append((tuple(path[1:]), x))
        try:
            params = self.base.with_overrides(vehicle) if vehicle else self.base
        except ParameterError as exc:
            return f"vehicle: {exc}", power, {}
        settings = {}
        for scen in self.by_scenario:
            s = copy.deepcopy(p["scenarios"][scen]["settings"])
            for path, x in scenario.get(scen, ()):
                if len(path) == 1:
                    s[path[0]] = x
                else:
                    s.setdefault(path[0], {})
                    s[path[0]] = dict(s[path[0]] or {})
                    s[path[0]][path[1]] = x
            settings[scen] = s
        return params, power, settings

    def __call__(self, design_id: int, values: dict) -> dict:
        return self.many([(design_id, values)])[0]

    def many(self, items) -> list[dict]:
        """Evaluate designs ``[(design_id, values), ...]``; their results in that order. The
        batched scenarios of all of them run first, together; then each design in turn."""
        p = self.payload
        prepared = [self._prepare(values) for _i, values in items]
        outcomes: dict[tuple, object] = {}
        for scen in self.batched:
            kind = p["scenarios"][scen]["kind"]
            ks = [k for k, (params, _pw, _s) in enumerate(prepared) if not isinstance(params, str)]
            jobs = [(prepared[k][0], prepared[k][2][scen], prepared[k][1]) for k in ks]
            try:
                got = M.BATCH_RUNNERS[kind](jobs, threads=self.threads)
            except Exception as exc:  # noqa: BLE001 - then every design of the task has it
                got = [exc] * len(jobs)
            for k, outcome in zip(ks, got):
                outcomes[k, scen] = outcome
        results = []
        for k, (design_id, _values) in enumerate(items):
            params, power, settings = prepared[k]
            metrics = {column: math.nan for column, _s, _m in p["metrics"]}
            if isinstance(params, str):
                results.append({"status": "failed", "error": params, "metrics": metrics})
                continue
            seed = design_seed(p["seed"], design_id)
            errors = []
            for scen, columns in self.by_scenario.items():
                try:
                    if (k, scen) in outcomes:
                        result = outcomes[k, scen]
                        if isinstance(result, BaseException):
                            raise result
                    else:
                        result = M.RUNNERS[p["scenarios"][scen]["kind"]](params, settings[scen],
                                                                         power, seed)
                    for column, metric in columns:
                        metrics[column] = float(result[metric])
                except M.ScenarioFailed as exc:
                    errors.append(f"{scen}: {exc}")
                except Exception as exc:  # noqa: BLE001 - a design's failure is a result, not a crash
                    errors.append(f"{scen}: {type(exc).__name__}: {exc}")
            results.append({"status": "failed" if errors else "ok",
                            "error": "; ".join(errors) or None, "metrics": metrics})
        return results


_EVALUATORS: dict[str, Evaluator] = {}


def _evaluator(payload: dict) -> Evaluator:
    ev = _EVALUATORS.get(payload["hash"])
    if ev is None:
        ev = _EVALUATORS[payload["hash"]] = Evaluator(payload)
    return ev


def evaluate_many(payload: dict, items) -> list[tuple]:
    """Evaluate designs ``[(design_id, values), ...]`` together: ``[(design_id, values,
    result), ...]``, each result with its share of the wall time and the worker's name (not
    part of the row)."""
    items = [(int(i), v) for i, v in items]
    t0 = time.perf_counter()
    results = _evaluator(payload).many(items)
    share = (time.perf_counter() - t0) / max(1, len(items))
    worker = f"{socket.gethostname()}:{os.getpid()}"
    for result in results:
        result["elapsed_s"], result["worker"] = share, worker
    return [(i, v, r) for (i, v), r in zip(items, results)]


def evaluate(payload: dict, design_id: int, values: dict) -> dict:
    """Evaluate one design; the result adds wall time and worker name (not part of the row)."""
    return evaluate_many(payload, [(design_id, values)])[0][2]


def _tasks(payload: dict, items):
    """``items`` cut into tasks of the study's batch size (in order)."""
    size = _evaluator(payload).batch_size()
    items = iter(items)
    while True:
        task = list(itertools.islice(items, size))
        if not task:
            return
        yield task


# ------------------------------------------------------------------------- local pool
_WORKER_PAYLOAD = None
PR_SET_PDEATHSIG = 1  # <linux/prctl.h>
PARENT_POLL_S = 0.5


def _parent_death_signal(sig: int = signal.SIGKILL) -> bool:
    """Ask Linux to send ``sig`` to this process when its parent dies (prctl(PR_SET_PDEATHSIG));
    False where that is not available."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(PR_SET_PDEATHSIG, int(sig), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def _exit_with_parent(parent_pid: int) -> None:
    """A worker dies with the study process, however that dies (SIGKILL included): the parent
    death signal where Linux has it, and on every system a thread that polls getppid() (the
    parent's death reparents the worker)."""
    _parent_death_signal(signal.SIGKILL)
    if os.getppid() != parent_pid:  # the parent died before the signal was armed
        os._exit(1)

    def watch():
        while os.getppid() == parent_pid:
            time.sleep(PARENT_POLL_S)
        os._exit(1)

    threading.Thread(target=watch, name="petrel-parent-watch", daemon=True).start()


def _init_worker(payload, parent_pid=None):
    global _WORKER_PAYLOAD
    if parent_pid is not None:
        _exit_with_parent(parent_pid)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    os.environ.update(THREAD_ENV)
    _WORKER_PAYLOAD = payload
    _EVALUATORS[payload["hash"]] = Evaluator(payload)


def _evaluate_in_worker(task):
    return evaluate_many(_WORKER_PAYLOAD, task)


@contextlib.contextmanager
def _environ(extra):
    old = {k: os.environ.get(k) for k in extra}
    os.environ.update(extra)
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


class SerialBackend:
    """In this process, one design at a time (debugging, tiny studies)."""

    name = "serial"

    def __init__(self, workers=None, address=None):
        self.workers = 1

    def __enter__(self):
        return self

    def start(self, payload):
        self.payload = payload

    def run(self, items):
        for task in _tasks(self.payload, items):
            yield from evaluate_many(self.payload, task)

    def __exit__(self, *exc):
        return False


class LocalBackend:
    """A pool of ``workers`` processes (default: all cores), started with 'spawn'."""

    name = "local"

    def __init__(self, workers=None, address=None):
        self.workers = max(1, int(workers or os.cpu_count() or 1))
        self.pool = None
        self._env = None

    def __enter__(self):
        return self

    def start(self, payload):
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        self.payload = payload
        self._env = _environ(THREAD_ENV)
        self._env.__enter__()
        self.pool = ProcessPoolExecutor(max_workers=self.workers,
                                        mp_context=multiprocessing.get_context("spawn"),
                                        initializer=_init_worker, initargs=(payload, os.getpid()))

    def run(self, items):
        from concurrent.futures import FIRST_COMPLETED, wait
        from concurrent.futures.process import BrokenProcessPool

        tasks = _tasks(self.payload, items)
        pending = {}
        window = 2 * self.workers

        def fill():
            while len(pending) < window:
                task = next(tasks, None)
                if task is None:
                    return
                pending[self.pool.submit(_evaluate_in_worker, task)] = task

        fill()
        while pending:
            done, _ = wait(list(pending), return_when=FIRST_COMPLETED)
            for fut in sorted(done, key=lambda f: pending[f][0][0]):
                task = pending.pop(fut)
                try:
                    results = fut.result()
                except BrokenProcessPool:
                    raise StudyError(f"a worker process died while evaluating design {task[0][0]} (or one "
                                     "beside it); the finished designs are stored: rerun with --resume") from None
                yield from results
            fill()

    def __exit__(self, *exc):
        if self.pool is not None:
            if exc[0] is not None:  # interrupted or failed: the designs in flight are not waited for
                for proc in list((getattr(self.pool, "_processes", None) or {}).values()):
                    with contextlib.suppress(Exception):
                        proc.terminate()
            self.pool.shutdown(wait=exc[0] is None, cancel_futures=True)
        if self._env is not None:
            self._env.__exit__(None, None, None)
        return False


class RayBackend:
    """Ray tasks, one design each: a running cluster (``address``) or a local Ray
    started here with ``workers`` CPUs. Workers must be able to import petrel_mj."""

    name = "ray"

    def __init__(self, workers=None, address=None):
        try:
            import ray  # noqa: F401
        except ImportError:
            raise StudyError("the ray backend needs Ray: pip install ray") from None
        self.workers = workers
        self.address = address
        self._owns = False

    def __enter__(self):
        return self

    def start(self, payload):
        import ray

        if not ray.is_initialized():
            kwargs = {"include_dashboard": False, "log_to_driver": False, "logging_level": "ERROR",
                      "runtime_env": {"env_vars": THREAD_ENV}}
            if self.address:
                ray.init(address=self.address, **kwargs)
            else:
                ray.init(num_cpus=max(1, int(self.workers or os.cpu_count() or 1)), **kwargs)
            self._owns = True
        self.cpus = max(1, int(ray.cluster_resources().get("CPU", 1)))
        # a task whose worker process dies (killed, a node lost) is run again elsewhere:
        # designs are deterministic, so the retry stores the same rows; an exception in
        # the evaluation itself is not retried (it is the design's result)
        self.remote = ray.remote(num_cpus=1, max_retries=RAY_RETRIES,
                                 retry_exceptions=False)(evaluate_many)
        self.payload = payload
        self.payload_ref = ray.put(payload)

    def run(self, items):
        import ray

        tasks = _tasks(self.payload, items)
        pending = {}
        window = 2 * self.cpus

        def fill():
            while len(pending) < window:
                task = next(tasks, None)
                if task is None:
                    return
                pending[self.remote.remote(self.payload_ref, task)] = task

        fill()
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            for ref in ready:
                task = pending.pop(ref)
                try:
                    results = ray.get(ref)
                except ray.exceptions.RayError as exc:
                    raise StudyError(f"Ray could not evaluate design {task[0][0]} ({type(exc).__name__}); "
                                     "the finished designs are stored: rerun with --resume") from None
                yield from results
            fill()

    def __exit__(self, *exc):
        if self._owns:
            import ray

            ray.shutdown()
        return False


def make_backend(name: str, workers=None, address=None):
    classes = {"local": LocalBackend, "ray": RayBackend, "serial": SerialBackend}
    if name not in classes:
        raise StudyError(f"unknown backend '{name}' (valid: {', '.join(BACKENDS)})")
    if address and name != "ray":
        raise StudyError("--address is for the ray backend")
    if workers is not None and (isinstance(workers, bool) or int(workers) < 1):
        raise StudyError(f"--workers must be >= 1, got {workers}")
    return classes[name](workers=workers, address=address)
