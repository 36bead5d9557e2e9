"""One run of the paper's setting, with the time the automata learners take.

Usage::

    python benchmarks/paper_labelling.py --task reward3 --agent rmax+lstar --steps 1e6

Runs run 0 of ``specs/experiments/robot_world_paper.toml --quick`` (its seed,
layout and options; the learners read 6,301 labels, a step's state and
action) for the given steps, and prints, every 200k steps, the wall time so
far, how many times EDSM ran (the EDSM agents' learner, and the L* agents'
model of the traces) and how long it took in all and at most, the largest
sample it ran on, and the sizes of the agent's automata. The merging
kernel is compiled (or loaded from numba's cache) before the clock starts.
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
from typing import Any

import gymnasium as gym

import nmrl
from nmrl.agents import make
from nmrl.experiments.config import load_config
from nmrl.experiments.runner import _with_gamma, plans
from nmrl.learn.edsm import warm_up

CHUNK = 200_000


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--task", default="reward3")
    parser.add_argument("--agent", default="rmax+lstar")
    parser.add_argument("--steps", type=float, default=1e6)
    args = parser.parse_args()
    source = sys.modules["nmrl.learn.edsm"]
    learn = source.attempt_merging
    calls: list[tuple[float, int]] = []

    def timed(tree: Any, *args: Any, **options: Any) -> Any:
        start = time.perf_counter()
        try:
            return learn(tree, *args, **options)
        finally:
            calls.append((time.perf_counter() - start, tree.n_nodes))

    source.attempt_merging = timed  # each attempt of the EDSM agents and the L* agents' model
    config = load_config("specs/experiments/robot_world_paper.toml", quick=True)
    chosen = [p for p in plans(config) if (p.task, p.agent, p.run) == (args.task, args.agent, 0)]
    if not chosen:
        parser.error(f"no run of {args.agent} on {args.task} in {config.name}")
    plan = chosen[0]
    env = gym.make(plan.env, reward_spec=plan.spec_text, **plan.env_options)
    agent = make(plan.agent, env, seed=plan.agent_seed, **_with_gamma(plan.options, plan.gamma))
    print(f"nmrl {nmrl.__version__}, Python {platform.python_version()}, {platform.machine()}")
    print(f"{args.task} {args.agent} run 0 of robot_world_paper --quick")
    print("| steps | s | EDSM calls | EDSM s | longest call s | largest tree (nodes) | automata |")
    print("|---:|---:|---:|---:|---:|---:|---|")
    warm_up(len(agent.alphabet or ()))  # numba compiles (or loads) the kernels first
    start = time.perf_counter()
    done = 0
    while done < args.steps:
        agent.learn(CHUNK)
        done += CHUNK
        seconds = [c[0] for c in calls]
        print(
            f"| {done / 1e6:.1f}M | {time.perf_counter() - start:.0f} | {len(calls)} "
            f"| {sum(seconds):.1f} | {max(seconds, default=0):.2f} "
            f"| {max((c[1] for c in calls), default=0):,} "
            f"| {[dfa.n_states for dfa in agent.automata]} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
