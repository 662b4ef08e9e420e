#!/usr/bin/env python
"""Benchmark of the batched rollouts (petrel_mj.rollout): steps per second of a large batch on
one and on two threads, and designs per minute of a simulation-based study.

    python scripts/bench_rollout.py [--rounds N] [--members B] [--seconds S] [--no-study]

``rollout_steps_per_s(threads)`` times one batch end to end (models built, start states,
rollout, paper-frame rows): ``members`` runs of ``seconds`` s at the default step,
each with its own controls. ``bare_rollout_steps_per_s(threads)`` times plain
``mujoco.rollout`` on the same batch (no project code: the machine's own ceiling for the
threads at this moment). ``study_sim_designs_per_min()`` runs a study of 600 s glides from
rest with their steady-state metrics (``simulate`` scenarios) end to end on 2 workers.
The main program interleaves the timings (:func:`rollout_rounds`: rounds of 1 and 2 threads
back to back, then bare 1 and 2, the order alternating), so the load of a shared machine hits
all alike, and prints medians and the median of the rounds' ratios.
"""
from __future__ import annotations

import argparse
import os
import platform
import resource
import statistics
import sys
import tempfile
import textwrap
import time
from pathlib import Path

import mujoco
import numpy as np
from mujoco import rollout as mj_rollout

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

import petrel_mj  # noqa: E402
from petrel_mj.engine import hook  # noqa: E402
from petrel_mj.engine.model import DEFAULT_TIMESTEP, build_model  # noqa: E402

MEMBERS = 64
SECONDS = 300.0  # s per member: 3000 steps at the default 0.1 s, so stepping, not set-up, is timed


def batch_controls(members: int = MEMBERS, seed: int = 0) -> list[dict]:
    """Glides and helices inside Table I, one per member (fixed by ``seed``)."""
    rng = np.random.default_rng(seed)
    return [{"dB": float(rng.uniform(-7, 7)), "dlp": float(rng.uniform(-0.1, 0.1)),
             "delta_v": float(rng.uniform(-0.7, 0.7)), "delta_r": float(rng.uniform(-0.5, 0.5))}
            for _ in range(members)]


def _rollout_timed(threads: int, members: int, seconds: float) -> tuple[float, float, int]:
    """(wall s, CPU s of this process, steps) of one petrel_mj.rollout call."""
    controls = batch_controls(members)
    cpu0, t0 = time.process_time(), time.perf_counter()
    rows = petrel_mj.rollout(controls=controls, duration=seconds, sample=1.0, threads=threads)
    wall, cpu = time.perf_counter() - t0, time.process_time() - cpu0
    assert rows.shape[0] == members and np.isfinite(rows).all()
    return wall, cpu, members * round(seconds / DEFAULT_TIMESTEP)


def rollout_steps_per_s(threads: int, *, members: int = MEMBERS, seconds: float = SECONDS) -> float:
    """MuJoCo steps per second of one petrel_mj.rollout call over ``members`` runs of
    ``seconds`` s on ``threads`` threads, end to end."""
    wall, _cpu, steps = _rollout_timed(threads, members, seconds)
    return steps / wall


def bare_rollout_steps_per_s(threads: int, *, members: int = MEMBERS,
                             seconds: float = SECONDS) -> float:
    """The same batch through plain mujoco.rollout (start states and controls prepared
    beforehand, not timed): what the machine gives the threads now."""
    model = build_model(petrel_mj.load(), scene=False)
    hook.install()
    nstep = round(seconds / DEFAULT_TIMESTEP)
    kind = mujoco.mjtState.mjSTATE_FULLPHYSICS
    sims, x0, ctrl = petrel_mj.Simulation(scene=False), [], []
    for c in batch_controls(members):
        sims.reset(c)
        x = np.empty(mujoco.mj_stateSize(model, kind))
        mujoco.mj_getState(sims.model, sims.data, x, kind)
        x0.append(x)
        ctrl.append(np.tile(sims.data.ctrl, (nstep, 1)))
    x0, ctrl = np.array(x0), np.array(ctrl)
    datas = [mujoco.MjData(model) for _ in range(threads)]
    with mj_rollout.Rollout(nthread=threads if threads > 1 else 0) as pool:
        t0 = time.perf_counter()
        pool.rollout([model] * members, datas, x0, ctrl)
        return members * nstep / (time.perf_counter() - t0)


def rollout_rounds(rounds: int, *, members: int = MEMBERS, seconds: float = SECONDS,
                   between=None) -> dict:
    """``rounds`` rounds of the batch: petrel_mj.rollout on 1 and 2 threads back to back, then
    plain mujoco.rollout the same way, the order of 1 and 2 alternating from round to round.
    Returns the medians of steps/s ("1", "2", "bare 1", "bare 2"), the medians of the rounds'
    ratios 2 / 1 ("scaling", "bare scaling": the two runs of a ratio lie a second apart, so
    a slow spell of a shared machine moves them less than a ratio of medians), each round's
    values ("rounds") and steps per CPU second of this process ("cpu 1", "cpu 2", medians).
    ``between``: called before each round (e.g. to wait for an idle machine)."""
    per = {k: [] for k in ("1", "2", "bare 1", "bare 2", "cpu 1", "cpu 2")}
    for k in range(rounds):
        if between is not None:
            between()
        order = (1, 2) if k % 2 == 0 else (2, 1)
        for n in order:
            wall, used, steps = _rollout_timed(n, members, seconds)
            per[str(n)].append(steps / wall)
            per[f"cpu {n}"].append(steps / used)
        for n in order:
            per[f"bare {n}"].append(bare_rollout_steps_per_s(n, members=members, seconds=seconds))
    out = {k: statistics.median(v) for k, v in per.items()}
    out["scaling"] = statistics.median(a / b for a, b in zip(per["2"], per["1"]))
    out["bare scaling"] = statistics.median(a / b for a, b in zip(per["bare 2"], per["bare 1"]))
    out["rounds"] = per
    return out


# --------------------------------------------------------------------------- the study
STUDY = textwrap.dedent("""\
    name: sim_glides
    description: >
      600 s glides from rest, read for their steady state: bladder, pitch-mass shift and the
      wing lift slope vary (a vehicle parameter: every design is its own model).
    vehicle: null
    seed: 0
    design:
      bladder: {set: [scenarios.glide.controls.dB], range: [-7, -2]}
      pitch_mass: {set: [scenarios.glide.controls.dlp], range: [-0.1, 0.1]}
      coefficients.Ya: {range: [4, 11]}
    scenarios:
      glide: {simulate: {controls: {dB: -5, dlp: 0.05}, duration: 600, sample: 1.0, u0: 0.01%(timestep)s}}
    metrics:
      speed: glide.glide_speed
      glide_ratio: glide.glide_ratio
      pitch: glide.pitch
      alpha: glide.alpha
      settling: glide.settling_time
    sampler: {kind: lhs, samples: %(designs)d, seed: 1}
    """)


def study_sim_designs_per_min(designs: int = 1000, workers: int = 2, backend: str = "local",
                              timestep: float | None = None, out=None) -> float:
    """Designs per minute of a study of ``designs`` simulated 600 s glides (steady-state and
    pitch-response metrics) on ``workers`` workers, end to end (``run_study``: workers
    started, designs evaluated, stored, CSV written); ``timestep`` None is the default 0.02 s."""
    from petrel_mj.studies.runner import load_study, run_study

    text = STUDY % {"designs": designs,
                    "timestep": "" if timestep is None else f", timestep: {timestep!r}"}
    with tempfile.TemporaryDirectory(prefix="bench_rollout_") as tmp:
        path = Path(tmp) / "sim_glides.yaml"
        path.write_text(text)
        study = load_study(path)
        cpu0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        summary = run_study(study, backend=backend, workers=workers, report=False,
                            output=Path(tmp) / "out" / "sim_glides.sqlite", progress=False,
                            log=lambda _text: None)
        wall = time.perf_counter() - t0
        cpu1 = resource.getrusage(resource.RUSAGE_CHILDREN)  # the pool's workers, reaped
    if summary["failed"]:
        raise RuntimeError(f"{summary['failed']} of {designs} designs failed")
    rate = 60.0 * summary["designs"] / wall
    if out is not None:
        cpu = (cpu1.ru_utime - cpu0.ru_utime) + (cpu1.ru_stime - cpu0.ru_stime)
        line = (f"study_sim_designs_per_min  {rate:10.0f}   ({designs} designs of 600 s glides, "
                f"{workers} workers ({backend}), time step {timestep or DEFAULT_TIMESTEP:g} s: "
                f"{wall:.1f} s wall, load {os.getloadavg()[0]:.2f})")
        if cpu > 0:  # the local backend: what the workers' own CPU time allows
            line += (f"\n  workers' CPU {cpu:.1f} s, {1e3 * cpu / designs:.0f} ms a design: "
                     f"{60.0 * designs * workers / cpu:.0f} designs/min on {workers} cores of their own")
        out(line)
    return rate


def _idle_share(seconds: float = 1.0) -> float:
    """Share of the machine's CPU time idle over ``seconds`` (Linux /proc/stat; 1.0 elsewhere)."""
    def read():
        with open("/proc/stat") as f:
            values = [int(x) for x in f.readline().split()[1:]]
        return values[3] + values[4], sum(values)  # idle + iowait, all
    try:
        idle0, all0 = read()
        time.sleep(seconds)
        idle1, all1 = read()
    except OSError:
        return 1.0
    return (idle1 - idle0) / max(1, all1 - all0)


def wait_quiet(share: float, patience: float) -> float:
    """Wait (at most ``patience`` s) until the other processes leave ``share`` of the CPUs
    idle for a second; returns the idle share found."""
    deadline = time.monotonic() + patience
    while True:
        idle = _idle_share()
        if idle >= share or time.monotonic() > deadline:
            return idle


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--members", type=int, default=MEMBERS)
    parser.add_argument("--seconds", type=float, default=SECONDS)
    parser.add_argument("--designs", type=int, default=1000)
    parser.add_argument("--timestep", type=float, default=None,
                        help="time step of the study's glides (default 0.02 s)")
    parser.add_argument("--no-study", dest="study", action="store_false")
    parser.add_argument("--quiet", type=float, default=0.0, metavar="SHARE",
                        help="before each round wait (up to --patience s) until SHARE of the "
                             "CPUs is idle (a shared machine: e.g. 0.9)")
    parser.add_argument("--patience", type=float, default=120.0)
    args = parser.parse_args(argv)
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
          f"load {os.getloadavg()[0]:.2f}; MuJoCo {mujoco.__version__}")
    rollout_steps_per_s(1, members=4, seconds=2.0)  # compile and warm up
    idle = []
    r = rollout_rounds(args.rounds, members=args.members, seconds=args.seconds,
                       between=(lambda: idle.append(wait_quiet(args.quiet, args.patience)))
                       if args.quiet else None)
    t = r["rounds"]
    rounds = [f"{a / b:.2f}" for a, b in zip(t["2"], t["1"])]
    bare = [f"{a / b:.2f}" for a, b in zip(t["bare 2"], t["bare 1"])]
    print(f"batch of {args.members} runs of {args.seconds:g} s, medians of {args.rounds} "
          "rounds (1 and 2 threads back to back, the order alternating)")
    print(f"rollout_steps_per_s_1thread   {r['1']:10.0f}")
    print(f"rollout_steps_per_s_2threads  {r['2']:10.0f}")
    print(f"rollout_scaling_2threads      {r['scaling']:10.2f}   (the median of the rounds' "
          f"ratios; target >= 1.7; ratio of the medians {r['2'] / r['1']:.2f})")
    print(f"  ratio of each round {', '.join(rounds)}; bare mujoco.rollout {', '.join(bare)}")
    if idle:
        print(f"  idle share of the CPUs before each round {', '.join(f'{x:.2f}' for x in idle)}")
    c1, c2 = r["cpu 1"], r["cpu 2"]
    print(f"  steps per CPU second 1 / 2 threads {c1:.0f} / {c2:.0f}: the second thread adds "
          f"{100 * (c1 / c2 - 1):+.1f} % CPU work (on 2 idle cores: ratio <= {2 * c2 / c1:.2f})")
    print(f"bare mujoco.rollout 1 / 2 threads {r['bare 1']:.0f} / {r['bare 2']:.0f}: scaling "
          f"{r['bare scaling']:.2f} (the machine's ceiling now); petrel_mj.rollout is "
          f"{r['1'] / r['bare 1']:.2f} / {r['2'] / r['bare 2']:.2f} of it")
    if args.study:
        study_sim_designs_per_min(args.designs, timestep=args.timestep, out=print)
    return 0


if __name__ == "__main__":
    sys.exit(main())
