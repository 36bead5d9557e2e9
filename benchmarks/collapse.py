"""R-max + EDSM on Robot World reward 4: the collapse, its cause, and counterfactual experience.

Usage::

    python benchmarks/collapse.py                  # run 0 of the quick protocol, 4M steps
    python benchmarks/collapse.py --run 1 --steps 2000000

The agent is R-max + EDSM with the settings and the seed of run ``--run`` of
``specs/experiments/robot_world.toml --quick`` (the seed is the config's). It
learns with and without ``counterfactual=True``; at each checkpoint (every
200k steps) its greedy policy is evaluated exactly: the normalised value,
its expected payments over the optimum's, the learned automata's sizes and
the automata changes so far. At the end, the same agent's model is planned
again without optimism (every pair tried once counts as known, untried ones
are worth the worst return): if that policy is near-optimal while R-max's own
is not, the automata and the model are right and R-max's optimism is what
holds the agent back.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import gymnasium as gym

import nmrl  # noqa: F401  (registers the environments)
from nmrl.agents import make
from nmrl.agents.algorithms.rmax import plan
from nmrl.experiments import load_config
from nmrl.solve import Evaluator

CONFIG = Path(__file__).parent.parent / "specs" / "experiments" / "robot_world.toml"


def measure(evaluator: Evaluator, agent: Any) -> tuple[float, float]:
    """The greedy policy's normalised value, and its payments over the optimum's."""
    e = evaluator.evaluate(agent.greedy_policy())
    return evaluator.rescale(e.value), float(e.payments.sum() / evaluator.optimal_payments.sum())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--run", type=int, default=0)
    parser.add_argument("--steps", type=int, default=4_000_000)
    parser.add_argument("--every", type=int, default=200_000)
    args = parser.parse_args()
    config = load_config(CONFIG, quick=True)
    seed = config.seeds[args.run][0]
    options = {**config.options_for("rmax+edsm"), "gamma": config.gamma}
    out = sys.stdout
    for counterfactual in (False, True):
        out.write(f"\n## counterfactual={counterfactual} (run {args.run}, agent seed {seed})\n\n")
        out.write("| steps | normalised | payments / optimum's | automata | changes | s |\n")
        out.write("|---|---:|---:|---|---:|---:|\n")
        env = gym.make("nmrl/RobotWorld-v0", reward_spec="robot_world/reward4")
        agent = make("rmax+edsm", env, seed=seed, counterfactual=counterfactual, **options)
        evaluator = Evaluator(env, gamma=config.gamma)
        started, done = time.perf_counter(), 0
        while done < args.steps:
            done = min(done + args.every, args.steps)
            agent.learn(max(done - agent.steps, 0))
            normalised, paid = measure(evaluator, agent)
            out.write(
                f"| {done / 1e6:.1f}M | {normalised:.3f} | {paid:.2f} "
                f"| {[d.n_states for d in agent.automata]} | {agent.hypothesis_changes} "
                f"| {time.perf_counter() - started:.0f} |\n"
            )
            out.flush()
        tables = agent.algorithm.tables
        plan(tables._replace(known=1, v_max=-float(evaluator.horizon or 60)))
        normalised, paid = measure(evaluator, agent)
        out.write(
            f"\nPlanned again without optimism: normalised {normalised:.3f}, "
            f"payments {paid:.2f} of the optimum's; views {tables.visits.shape[0]:,}, "
            f"acted in {int((tables.visits.sum(axis=1) > 0).sum()):,}, pairs known "
            f"{int((tables.visits >= tables.known).sum()):,}\n"
        )


if __name__ == "__main__":
    main()
