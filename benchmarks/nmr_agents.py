"""NMR-agent benchmark: environment steps until the greedy policy is near-optimal.

Usage::

    python benchmarks/nmr_agents.py                       # all 8 tasks, all agents, 20 seeds
    python benchmarks/nmr_agents.py --env bandit --seeds 5
    python benchmarks/nmr_agents.py --tasks rw4 --agents rmax+lstar rmax+oracle
    python benchmarks/nmr_agents.py --env rw --agents rmax+edsm --set 'relearn="always"'

For each (task, agent, seed) the agent learns in chunks of ``every`` steps;
after each chunk its greedy policy is evaluated exactly
(:meth:`nmrl.solve.Evaluator.normalised`: 0 is random play, 1 the optimum). The
figure is the first checkpoint from which every later checkpoint, up to the
budget, is at least 0.95: "steps to 95 %". Runs that never get there count as
not reached (shown as ``>budget``); medians and percentiles are taken over
all seeds, unreached runs ranked last. The table gives the
median and the 25th–75th percentiles over the seeds, how many reached 95 %,
and the ratio of the median to the oracle agent's with the same RL algorithm.

All agents with one RL algorithm on one environment share its settings
(``SETTINGS``: exploration schedule and RL options, chosen so that the oracle
agent gets there within the budget; the learned-automaton agents get the
same), and every agent's own options are its defaults. Runs go in parallel
over the cores (``--workers``).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import time
import warnings
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import gymnasium as gym
import numpy as np

import nmrl
from nmrl.agents import make
from nmrl.solve import Evaluator

TASKS = {
    **{f"bandit{i}": ("nmrl/NonMarkovianBandit-v0", f"bandit/reward{i}") for i in range(1, 5)},
    **{f"rw{i}": ("nmrl/RobotWorld-v0", f"robot_world/reward{i}") for i in range(1, 5)},
}
AGENTS = (
    "qlearning+oracle",
    "qlearning+lstar",
    "qlearning+edsm",
    "rmax+oracle",
    "rmax+lstar",
    "rmax+edsm",
)
# Per environment: budget, checkpoint interval, and the options every agent gets
# (those an agent does not take are dropped for it).
SETTINGS: dict[str, dict[str, Any]] = {
    "bandit": {
        "budget": 300_000,
        "every": 1_000,
        "common": {"epsilon_decay": 1e-5},
        # Optimistic initial values: with 0, oracle Q-learning settles on a
        # cycle that pays every 7 steps on reward 2 (see the agents docs).
        "qlearning": {"initial_value": 20.0},
        "rmax": {"replan_interval": 2_000},
    },
    "rw": {
        "budget": 6_000_000,
        "every": 100_000,
        "common": {},
        "qlearning": {"epsilon_decay": 1e-6, "epsilon_end": 0.05},
        # R-max explores by itself: little extra randomness, and K = 5.
        "rmax": {
            "epsilon_start": 0.3,
            "epsilon_end": 0.05,
            "epsilon_decay": 1e-7,
            "known_threshold": 5,
        },
    },
}


def settings(task: str) -> dict[str, Any]:
    return SETTINGS["bandit" if task.startswith("bandit") else "rw"]


def options(task: str, agent: str) -> dict[str, Any]:
    s = settings(task)
    rl = agent.partition("+")[0]
    return {**s["common"], **s[rl]}


def run(
    task: str, agent: str, seed: int, budget: int, every: int, extra: dict[str, Any]
) -> list[tuple[int, float]]:
    """The learning curve: (steps, normalised value) after each chunk."""
    env_id, spec = TASKS[task]
    env = gym.make(env_id, reward_spec=spec)
    learner = make(agent, env, seed=seed, **options(task, agent), **extra)
    evaluator = Evaluator(env)  # after make(): Robot World's layout comes with the first reset
    curve = []
    while learner.steps < budget:
        learner.learn(every)
        curve.append((learner.steps, evaluator.normalised(learner.greedy_policy())))
    return curve


def steps_to(curve: list[tuple[int, float]], level: float = 0.95) -> float:
    """The first checkpoint from which the value stays at or above ``level`` (inf if none)."""
    reached = math.inf
    for steps, value in reversed(curve):
        if value < level:
            break
        reached = steps
    return reached


def job(
    args: tuple[str, str, int, int, int, dict[str, Any]],
) -> tuple[str, str, int, float, float, float]:
    task, agent, seed, budget, every, extra = args
    warnings.simplefilter("ignore")
    start = time.perf_counter()
    curve = run(task, agent, seed, budget, every, extra)
    return task, agent, seed, steps_to(curve), curve[-1][1], time.perf_counter() - start


def fmt(x: float, budget: int) -> str:
    return f">{budget / 1e3:.0f}k" if math.isinf(x) else f"{x / 1e3:.0f}k"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", choices=["bandit", "rw", "all"], default="all")
    parser.add_argument("--tasks", nargs="*")
    parser.add_argument("--agents", nargs="*", default=list(AGENTS))
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--budget", type=int, help="override the environment's budget")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument(
        "--set",
        nargs="*",
        default=[],
        metavar="KEY=JSON",
        help="extra options for the learned-automaton agents, e.g. relearn='\"always\"'",
    )
    args = parser.parse_args()
    extra = {k: json.loads(v) for k, _, v in (item.partition("=") for item in args.set)}
    tasks = args.tasks or [t for t in TASKS if args.env == "all" or t.startswith(args.env)]
    jobs = []
    for task in tasks:
        s = settings(task)
        budget = args.budget or s["budget"]
        for agent in args.agents:
            learned = agent.partition("+")[2] in ("lstar", "edsm")
            mine = {k: v for k, v in extra.items() if learned}
            jobs += [(task, agent, seed, budget, s["every"], mine) for seed in range(args.seeds)]
    print(
        f"nmrl {nmrl.__version__}, Python {platform.python_version()}, "
        f"{platform.machine()}, {args.workers} workers, {args.seeds} seeds"
        + (f", learned-automaton agents with {extra}" if extra else "")
    )
    start = time.perf_counter()
    results: dict[tuple[str, str], list[tuple[float, float, float]]] = {}
    with ProcessPoolExecutor(args.workers) as pool:
        for task, agent, _, steps, final, wall in pool.map(job, jobs):
            results.setdefault((task, agent), []).append((steps, final, wall))
    print(f"{'task':8} {'agent':17} {'median':>8} {'25-75%':>15} {'reached':>8} "
          f"{'x oracle':>8} {'final':>6} {'s/run':>6}")  # fmt: skip
    for task in tasks:
        budget = args.budget or settings(task)["budget"]
        for agent in args.agents:
            rows = results[(task, agent)]
            steps = np.array([r[0] for r in rows])
            median, lo, hi = (
                float(np.percentile(steps, p, method="nearest")) for p in (50, 25, 75)
            )
            oracle = results.get((task, agent.partition("+")[0] + "+oracle"))
            ratio = ""
            if oracle is not None:
                o = float(np.percentile([r[0] for r in oracle], 50, method="nearest"))
                ratio = f"{median / o:.2f}" if math.isfinite(median) and math.isfinite(o) else "-"
            reached = int(np.isfinite(steps).sum())
            print(
                f"{task:8} {agent:17} {fmt(median, budget):>8} "
                f"{fmt(lo, budget) + '-' + fmt(hi, budget):>15} {reached:>5}/{len(rows):<2} "
                f"{ratio:>8} {np.mean([r[1] for r in rows]):6.3f} {np.mean([r[2] for r in rows]):6.1f}"
            )
    print(f"total {time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()
