"""The exact optimal reward per step of every Office and Craft task, against the published ones.

Usage::

    python benchmarks/optimal_per_step.py                 # Office, and Craft maps 0-10
    python benchmarks/optimal_per_step.py --craft-maps 1  # Craft map 1 only

For each task (and Craft map) the solver computes an optimal policy of the
product (value iteration, gamma = 0.9) and its expected reward per step
played epsilon-greedily with epsilon = 0.1, the reward-machine benchmarks'
normalisation: per episode (the mean of each episode's reward over its
length) and overall (expected reward over expected length); and with
epsilon = 0, where it is one over the shortest successful episode. The
published values (Office, Craft map 1) are printed beside them, with the
ratio published / nmrl's per-episode value, and the time the solver took.
"""

from __future__ import annotations

import argparse
import platform
import sys
import time

import gymnasium as gym

import nmrl
from nmrl.solve import Evaluator

#: The published optimal rewards per step (benchmarks' README), task 1 first.
_CRAFT_1 = "0.02935 0.08145 0.03687 0.04017 0.02378 0.01669 0.01933 0.02640 0.01448 0.01608"
PUBLISHED = {
    ("office", None): (0.07293, 0.03137, 0.03134, 0.02807),
    ("craft", 1): tuple(float(v) for v in _CRAFT_1.split()),
}


def rows(domain: str, world: int | None, tasks: int) -> None:
    env_id = "nmrl/OfficeWorld-v0" if domain == "office" else "nmrl/CraftWorld-v0"
    options = {} if world is None else {"map": world}
    published = PUBLISHED.get((domain, world))
    for task in range(1, tasks + 1):
        start = time.perf_counter()
        env = gym.make(env_id, reward_spec=f"{domain}/t{task}", **options)
        evaluator = Evaluator(env)
        greedy = evaluator.optimal_reward_per_step(0.1)
        plain = evaluator.optimal_reward_per_step(0.0)
        seconds = time.perf_counter() - start
        shortest = round(1 / plain.per_episode) if plain.per_episode else None
        theirs = published[task - 1] if published else None
        ratio = f"{theirs / greedy.per_episode:.3f}" if theirs and greedy.per_episode else ""
        print(
            f"| {domain} | {'' if world is None else world} | t{task} | {shortest} | "
            f"{greedy.per_episode:.5f} | {greedy.overall:.5f} | {plain.per_episode:.5f} | "
            f"{theirs if theirs is not None else ''} | {ratio} | {seconds:.1f} |",
            flush=True,
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--craft-maps", type=int, nargs="*", default=list(range(11)))
    args = parser.parse_args()
    print(f"nmrl {nmrl.__version__}, Python {sys.version.split()[0]}, {platform.machine()}")
    print()
    print(
        "| domain | map | task | shortest | per episode (eps 0.1) | overall (eps 0.1) | "
        "eps 0 | published | published / nmrl | s |"
    )
    print("|---|---|---|---:|---:|---:|---:|---:|---:|---:|")
    rows("office", None, 4)
    for world in args.craft_maps:
        rows("craft", world, 10)


if __name__ == "__main__":
    main()
