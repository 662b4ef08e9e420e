#!/usr/bin/env python
"""Train a stable-baselines3 agent on a PETREL task and compare it with the task's baseline.

    python scripts/train.py depth_hold --algo ppo --steps 50000 --output runs/depth_hold

Needs the ``rl`` extra (``pip install '.[rl]'``: stable-baselines3 and torch). The task is
the Gymnasium environment ``petrel_mj/<Task>-v0`` (actions in [-1, 1], observations as a
Dict, flattened here with ``gymnasium.wrappers.FlattenObservation`` for an MLP policy);
episodes are ``--episode-seconds`` long (default: the task's own time limit).

Every ``--eval-every`` training steps the current policy flies ``--eval-episodes`` episodes
of fixed seeds, deterministically; its score is the task's mean reward per control step,
the number ``petrel-mj run`` prints for the baseline controller, which flies the same seeds.
Writes, into ``--output`` (each file through a temporary file and a rename):

* ``learning_curve.png``: the policy's score against training steps, the baseline's as a line;
* ``summary.json``: task, algorithm, steps, wall seconds, the final and the baseline scores
  and the curve;
* ``model.zip``: the trained policy (``stable_baselines3.PPO.load`` / ``SAC.load``).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

ALGORITHMS = ("ppo", "sac")


def _need_rl():
    try:
        import stable_baselines3  # noqa: F401
    except ImportError:
        sys.exit("scripts/train.py: stable-baselines3 is not installed; install the rl extra: "
                 "pip install '.[rl]'")


def make_env(task: str, seconds: float | None, seed: int):
    import gymnasium

    from petrel_mj import tasks

    environment_kwargs = {} if seconds is None else {"time_limit": seconds}
    env = gymnasium.make(tasks.gym_env.gym_id(task), task_kwargs={"random": seed},
                         environment_kwargs=environment_kwargs)
    return gymnasium.wrappers.FlattenObservation(env)


def policy_score(model, task: str, seconds: float | None, seeds) -> float:
    """Mean reward per control step of ``model`` (deterministic) over episodes of ``seeds``."""
    scores = []
    for seed in seeds:
        env = make_env(task, seconds, seed)
        obs, _ = env.reset(seed=seed)
        total, steps, done = 0.0, 0, False
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, reward, terminated, truncated, _ = env.step(action)
            total, steps, done = total + reward, steps + 1, terminated or truncated
        scores.append(total / max(steps, 1))
        env.close()
    return float(np.mean(scores))


def baseline_score(task: str, seconds: float | None, seeds) -> float:
    """The same score for the task's baseline controller (tasks.controllers)."""
    from petrel_mj import tasks
    from petrel_mj.tasks.controllers import baseline_for, run_episode

    scores = []
    for seed in seeds:
        env = tasks.load(task, task_kwargs={"random": seed},
                         environment_kwargs={} if seconds is None else {"time_limit": seconds})
        score, _ = run_episode(env, baseline_for(env))
        scores.append(score)
    return float(np.mean(scores))


def plot_curve(path: Path, task: str, algo: str, curve, baseline: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from petrel_mj.atomic import atomic_path

    fig, ax = plt.subplots(figsize=(6.5, 4))
    steps, scores = zip(*curve)
    ax.plot(steps, scores, "o-", label=f"{algo.upper()} policy (deterministic)")
    ax.axhline(baseline, color="grey", ls="--", label=f"baseline controller: {baseline:.3f}")
    ax.set_xlabel("training steps (control steps)")
    ax.set_ylabel("score: mean reward per step")
    ax.set_ylim(0.0, 1.0)
    ax.set_title(f"{task}: learning curve")
    ax.legend(fontsize=8, loc="lower right")
    with atomic_path(path, suffix=".tmp.png") as tmp:
        fig.savefig(tmp, dpi=110, bbox_inches="tight")
    plt.close(fig)


def train(task: str, algo: str, steps: int, output: Path, *, seed: int = 0,
          eval_every: int | None = None, eval_episodes: int = 2,
          episode_seconds: float | None = None, progress: bool = False) -> dict:
    import stable_baselines3 as sb3
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.logger import Logger

    from petrel_mj.atomic import atomic_path, write_text

    output.mkdir(parents=True, exist_ok=True)
    eval_every = eval_every or max(1, steps // 5)
    seeds = [1000 + k for k in range(eval_episodes)]
    cls = {"ppo": sb3.PPO, "sac": sb3.SAC}[algo]
    kwargs = {"n_steps": min(2048, max(64, eval_every)), "batch_size": 64} if algo == "ppo" else {}
    model = cls("MlpPolicy", make_env(task, episode_seconds, seed), seed=seed, verbose=0,
                device="cpu", **kwargs)
    # a logger with no outputs: SB3's default one makes an empty SB3-<date> folder in the
    # temporary directory at every learn(); what this run reports goes to ``output``
    model.set_logger(Logger(None, []))
    curve = []
    t0 = time.perf_counter()
    evaluating = [0.0]

    class Evaluate(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps % eval_every == 0:
                t = time.perf_counter()
                curve.append((self.num_timesteps, policy_score(model, task, episode_seconds, seeds)))
                evaluating[0] += time.perf_counter() - t
                if progress:
                    print(f"  {self.num_timesteps} steps: score {curve[-1][1]:.3f}", flush=True)
            return True

    model.learn(total_timesteps=steps, callback=Evaluate(), progress_bar=False)
    wall = time.perf_counter() - t0
    # the last point is the policy as trained and saved (after its last update)
    final = (model.num_timesteps, policy_score(model, task, episode_seconds, seeds))
    if curve and curve[-1][0] == final[0]:
        curve[-1] = final
    else:
        curve.append(final)
    baseline = baseline_score(task, episode_seconds, seeds)
    with atomic_path(output / "model.zip", suffix=".tmp.zip") as tmp:
        model.save(tmp)
    plot_curve(output / "learning_curve.png", task, algo, curve, baseline)
    summary = {"task": task, "algo": algo, "steps": int(model.num_timesteps), "seed": seed,
               "episode_seconds": episode_seconds, "eval_seeds": seeds,
               "wall_s": wall, "wall_s_training": wall - evaluating[0],
               "final_score": curve[-1][1], "baseline_score": baseline,
               "curve": [{"steps": int(s), "score": float(v)} for s, v in curve]}
    write_text(output / "summary.json", json.dumps(summary, indent=1) + "\n")
    return summary


def main(argv=None) -> int:
    from petrel_mj import tasks

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("task", choices=tasks.ALL)
    parser.add_argument("--algo", choices=ALGORITHMS, default="ppo")
    parser.add_argument("--steps", type=int, default=50_000, help="training steps (control steps)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--output", type=Path, default=None,
                        help="folder for the figure, summary and model (default: runs/TASK-ALGO)")
    parser.add_argument("--eval-every", type=int, default=None, help="default: steps / 5")
    parser.add_argument("--eval-episodes", type=int, default=2)
    parser.add_argument("--episode-seconds", type=float, default=None,
                        help="episode length, s (default: the task's time limit)")
    args = parser.parse_args(argv)
    if args.steps < 1 or (args.eval_every is not None and args.eval_every < 1):
        parser.error("--steps and --eval-every must be positive")
    if args.episode_seconds is not None and not (math.isfinite(args.episode_seconds)
                                                 and args.episode_seconds > 0):
        parser.error("--episode-seconds must be a positive number of seconds")
    _need_rl()
    output = args.output or Path("runs") / f"{args.task}-{args.algo}"
    summary = train(args.task, args.algo, args.steps, output, seed=args.seed,
                    eval_every=args.eval_every, eval_episodes=args.eval_episodes,
                    episode_seconds=args.episode_seconds, progress=True)
    print(f"{args.task} {args.algo.upper()}: {summary['steps']} steps in {summary['wall_s']:.0f} s, "
          f"score {summary['final_score']:.3f} (baseline controller {summary['baseline_score']:.3f}); "
          f"{output / 'learning_curve.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
