"""Agent benchmark: steps per second of the learning loops, and the exact optimal values.

Usage::

    python benchmarks/agents.py                 # 5M steps per compiled run
    python benchmarks/agents.py --steps 20000000

For the bandit (reward 4) and Robot World (reward 4), on one core: every RL
algorithm (``nmrl.agents.ALGORITHMS``), vanilla and oracle, on the compiled fast path and on the Python
path, next to a plain gymnasium-API loop (``gym.make`` with the reward spec,
random actions, no learning) on the same task. The compiled runs are timed
after a warm-up call (numba's compilation or cache load is excluded); the
figure is environment steps per second including R-max's planning. Then the
exact optimal value of each of the paper's 8 tasks, with the total time.
"""

from __future__ import annotations

import argparse
import platform
import time
import warnings

import gymnasium as gym
import numpy as np

import nmrl
from nmrl.agents import make as make_agent

TASKS = {
    "bandit": ("nmrl/NonMarkovianBandit-v0", "bandit/reward4"),
    "robot_world": ("nmrl/RobotWorld-v0", "robot_world/reward4"),
}


def make(task: str) -> gym.Env:  # type: ignore[type-arg]
    env_id, spec = TASKS[task]
    return gym.make(env_id, reward_spec=spec)


def gym_loop(task: str, steps: int) -> float:
    env = make(task)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    actions = rng.integers(env.action_space.n, size=steps)
    start = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(int(a))
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - start)


def agent_rate(task: str, name: str, compiled: bool, steps: int) -> tuple[float, str]:
    agent = make_agent(name, make(task), seed=0, compiled=compiled)
    agent.learn(1000)  # warm-up: compilation or cache load
    start = time.perf_counter()
    agent.learn(steps)
    rate = steps / (time.perf_counter() - start)
    plans = getattr(agent.algorithm, "plans", None)
    return rate, f"{plans} plans" if plans is not None else ""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=5_000_000, help="steps per compiled run")
    parser.add_argument("--python-steps", type=int, default=100_000, help="steps per Python run")
    parser.add_argument("--algorithms", nargs="*", default=sorted(nmrl.agents.ALGORITHMS))
    args = parser.parse_args()
    warnings.filterwarnings("ignore")
    print(f"# nmrl agents benchmark: {platform.machine()}, Python {platform.python_version()}")
    print(f"# compiled runs: {args.steps:,} steps; Python runs: {args.python_steps:,} steps\n")
    print("| task | agent | view | compiled (M steps/s) | Python path (k steps/s) | note |")
    print("|---|---|---|---|---|---|")
    loops = {}
    for task in TASKS:
        loops[task] = gym_loop(task, args.python_steps)
        for algorithm in args.algorithms:
            for oracle in (False, True):
                name = f"{algorithm}+oracle" if oracle else algorithm
                fast, note = agent_rate(task, name, True, args.steps)
                slow, _ = agent_rate(task, name, False, args.python_steps)
                print(
                    f"| {task} | {algorithm} | {'oracle' if oracle else 'vanilla'} "
                    f"| {fast / 1e6:.2f} | {slow / 1e3:.1f} | {note} "
                    f"{fast / loops[task]:.0f}x the gymnasium loop |",
                    flush=True,
                )
    print()
    for task, rate in loops.items():
        print(f"plain gymnasium loop, {task}: {rate / 1e3:.1f} k steps/s")
    print("\n| task | optimal value | seconds |")
    print("|---|---|---|")
    total = 0.0
    for env_id, family in (
        ("nmrl/NonMarkovianBandit-v0", "bandit"),
        ("nmrl/RobotWorld-v0", "robot_world"),
    ):
        for i in range(1, 5):
            env = gym.make(env_id, reward_spec=f"{family}/reward{i}")
            env.reset(seed=0)
            start = time.perf_counter()
            value = nmrl.solve.optimal_value(env)
            seconds = time.perf_counter() - start
            total += seconds
            print(f"| {family}/reward{i} | {value:.6f} | {seconds:.3f} |")
    print(f"\nall 8 optimal values: {total:.2f} s")


if __name__ == "__main__":
    main()
