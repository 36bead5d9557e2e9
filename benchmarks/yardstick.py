"""Which measure separates an agent that learned the non-Markovian reward from one that did not.

Usage::

    python benchmarks/yardstick.py                 # Robot World rewards 1-4, 3M steps, seed 0
    python benchmarks/yardstick.py --steps 1000000 --seeds 0 1 2

For each task, vanilla R-max (which sees only the observation) and R-max on
the product with the true reward DFAs learn for ``--steps`` steps with the
settings of ``specs/experiments/robot_world.toml``; then their greedy
policies are evaluated exactly (:meth:`nmrl.solve.Evaluator.evaluate`): the
normalised value (0 random play, 1 the optimum), the expected payments per
episode against an optimal policy's, and the regret in units of the reward.
"""

from __future__ import annotations

import argparse
import sys

import gymnasium as gym

import nmrl  # noqa: F401  (registers the environments)
from nmrl.agents import make
from nmrl.solve import Evaluator

RMAX = {"epsilon_start": 0.3, "epsilon_end": 0.05, "epsilon_decay": 1e-7, "known_threshold": 5}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=3_000_000)
    parser.add_argument("--seeds", type=int, nargs="*", default=[0])
    parser.add_argument("--tasks", nargs="*", default=[f"reward{i}" for i in range(1, 5)])
    args = parser.parse_args()
    out = sys.stdout
    out.write("| task | agent | seed | normalised | payments / optimum's | regret (rewards) |\n")
    out.write("|---|---|---:|---:|---:|---:|\n")
    for task in args.tasks:
        for name in ("rmax", "rmax+oracle"):
            for seed in args.seeds:
                env = gym.make("nmrl/RobotWorld-v0", reward_spec=f"robot_world/{task}")
                agent = make(name, env, seed=seed, **RMAX)
                evaluator = Evaluator(env)  # after make(): its reset fixes the layout
                agent.learn(args.steps)
                e = evaluator.evaluate(agent.greedy_policy())
                paid, best = e.payments.sum(), evaluator.optimal_payments.sum()
                out.write(
                    f"| {task} | {name} | {seed} | {evaluator.rescale(e.value):.3f} "
                    f"| {paid:.3f} / {best:.3f} | {evaluator.regret(e.value):.2f} |\n"
                )
                out.flush()


if __name__ == "__main__":
    main()
