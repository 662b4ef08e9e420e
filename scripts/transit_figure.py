#!/usr/bin/env python
"""The figure of docs/environment.md: a saw-tooth transit through a cross current, with its
energy trace.

    python scripts/transit_figure.py [--output docs/transit.png] [--current 0.1] [--seed 0]

Runs the ``transit`` task (glide mode, default route) with its baseline controller and plots
the plan-view track against the waypoints, depth against time, and the energy used with the
power drawn. Prints the episode's metrics.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from petrel_mj import tasks  # noqa: E402
from petrel_mj.tasks.controllers import baseline_for, run_episode  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output", default="docs/transit.png")
    parser.add_argument("--current", type=float, default=0.1,
                        help="cross current toward -y (zeta), m/s")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    env = tasks.load("transit", {"random": args.seed, "current": (0.0, 0.0, args.current)})
    controller = baseline_for(env)
    physics = env.physics
    times, energy, power, depth, plan = [], [], [], [], []

    def recording(timestep):  # the state at every control step, then the controller's action
        times.append(float(physics.data.time))
        energy.append(physics.meter.energy)
        power.append(physics.meter.power)
        depth.append(physics.depth())
        p = physics.position()
        plan.append((p[0], -p[2]))
        return controller(timestep)

    _mean, steps = run_episode(env, _Wrapped(controller, recording))
    metrics = controller.metrics()
    print(f"transit, glide, cross current {args.current} m/s: {steps} control steps, "
          + ", ".join(f"{k} {v:.4g}" for k, v in metrics.items()))
    t, e, pw, d, xy = map(np.asarray, (times, energy, power, depth, plan))

    fig, axes = plt.subplots(3, 1, figsize=(7.0, 8.2), constrained_layout=True)
    ax = axes[0]
    ax.plot(xy[:, 0], xy[:, 1], "k-", lw=1.2, label="track over ground")
    way = np.array(env.task.config["waypoints"], float)
    ax.plot([0.0, *way[:, 0]], [0.0, *way[:, 1]], "o--", color="tab:blue", ms=6,
            label="route and waypoints")
    ax.annotate("", xy=(150, 140), xytext=(150, 220),  # the current flows toward -y
                arrowprops={"arrowstyle": "-|>", "color": "tab:red", "lw": 1.5})
    ax.text(165, 170, f"current {args.current:g} m/s", color="tab:red", fontsize=9)
    ax.set_xlabel("x = xi [m]")
    ax.set_ylabel("y = -zeta [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title("plan view", fontsize=10)
    ax = axes[1]
    ax.plot(t, -d, "k-", lw=1.0)
    ax.set_ylabel("eta [m]")
    ax.set_title("depth: the saw-tooth, a GPS fix at each surfacing", fontsize=10)
    ax = axes[2]
    ax.plot(t, e / 1e3, "k-", lw=1.2, label="energy used [kJ]")
    ax.set_ylabel("energy [kJ]")
    ax.set_xlabel("t [s]")
    twin = ax.twinx()
    twin.plot(t, pw, "-", color="tab:orange", lw=0.6, alpha=0.8, label="power [W]")
    twin.set_ylabel("power [W]", color="tab:orange")
    ax.set_title("energy: hotel load, the pump at the bottom of each tooth, servos", fontsize=10)
    fig.savefig(args.output, dpi=110)
    print(f"wrote {args.output}")


class _Wrapped:
    """The controller with a recording call (run_episode calls ``controller(timestep)``)."""

    def __init__(self, controller, call):
        self._controller, self._call = controller, call

    def __call__(self, timestep):
        return self._call(timestep)

    def __getattr__(self, name):
        return getattr(self._controller, name)


if __name__ == "__main__":
    main()
