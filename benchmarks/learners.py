"""Learner benchmark: nmrl's L*, KV, L# and EDSM, side by side with AALpy 2.0.

Usage::

    python benchmarks/learners.py                                   # nmrl only
    python benchmarks/learners.py --aalpy-python /tmp/bench-aalpy/bin/python

AALpy is installed in its own virtual environment, never in nmrl's (see
benchmarks/RESULTS.md). Three parts:

1. Active learning of random minimal DFAs (``random_dfa(..., minimal=True)``
   of 20, 50, 100, 200 states over 2, 4 and 8 symbols, ``--seeds`` targets
   each, drawn from ``--seed-base``; pass a new one to measure on targets no
   one has tuned on)
   with a teacher that answers equivalence queries with a shortest
   counterexample. Membership queries are counted two ways: *words* (distinct
   words asked, the textbook count; counterexamples not included) and *resets* (queries
   asked when each answer also labels the word's prefixes, which is how AALpy's
   cache counts); equivalence queries and seconds are given for both. Seconds
   exclude the equivalence oracle, for both tools, and are the best of 3 runs
   per target, averaged over the targets.
2. EDSM on Abbadingo-style problems (64- and 128-state targets, several
   training-set sizes, ``--seeds`` problems each): problems solved (test
   accuracy >= 99 %), learned states, seconds; also EDSM with its search
   option (``--search``, on targets up to ``--search-max-target`` states).
   AALpy's EDSM is slow, so it runs on the first ``--aalpy-edsm`` problems of
   each column only.
3. The paper's bandit rewards: L* and KV queries, and the episodes of uniformly
   random 20-step play after which EDSM returns exactly the reward's DFA.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from nmrl.automata import Alphabet, random_dfa
from nmrl.learn import (
    KV,
    DFATeacher,
    LSharp,
    LStar,
    TraceStore,
    abbadingo_problem,
    edsm,
    learn,
)
from nmrl.learn.edsm import warm_up
from nmrl.spec import load_spec

HERE = Path(__file__).resolve().parent


class TimedTeacher(DFATeacher):
    """A DFA teacher that keeps the time spent in equivalence queries apart."""

    def __init__(self, *args, **kwargs):  # type: ignore[no-untyped-def]
        super().__init__(*args, **kwargs)
        self.equivalence_seconds = 0.0

    def equivalence(self, hypothesis):  # type: ignore[no-untyped-def]
        start = time.perf_counter()
        try:
            return super().equivalence(hypothesis)
        finally:
            self.equivalence_seconds += time.perf_counter() - start


def run_nmrl_active(learner_class, target, repeat: int = 3):  # type: ignore[no-untyped-def]
    """Best-of-``repeat`` seconds and the counts, each answer labelling only its
    word (*words*) and labelling its prefixes too (*resets*, through a store)."""
    best = {"words": float("inf"), "resets": float("inf")}
    runs = {}
    for mode in best:
        for _ in range(repeat):
            store = TraceStore(target.alphabet) if mode == "resets" else None
            teacher = TimedTeacher(target, store=store)
            learner = learner_class(target.alphabet, store=store, reward="target")
            start = time.perf_counter()
            dfa = learn(learner, teacher)
            seconds = time.perf_counter() - start - teacher.equivalence_seconds
            best[mode] = min(best[mode], seconds)
            assert dfa == target.minimize()
        runs[mode] = learner.stats
    return {
        "words": runs["words"].membership_queries,
        "resets": runs["resets"].membership_queries,
        "equivalence_queries": runs["words"].equivalence_queries,
        "equivalence_queries_resets": runs["resets"].equivalence_queries,
        "seconds": best["words"],
        "seconds_resets": best["resets"],
    }


def run_aalpy(python: str, job: dict) -> dict:
    result = subprocess.run(
        [python, str(HERE / "competitors" / "aalpy_learners.py")],
        input=json.dumps(job),
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(result.stdout)


def mean(values: list[float]) -> float:
    return statistics.fmean(values) if values else float("nan")


def active_part(args: argparse.Namespace) -> None:
    print("## Active learning: random minimal DFAs, shortest counterexamples\n")
    print(
        "| k | n | learner | nmrl words | nmrl resets | AALpy resets "
        "| nmrl EQ, words / resets | AALpy EQ | nmrl s, words / resets | AALpy s |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for k in args.symbols:
        alphabet = Alphabet.events([f"i{j}" for j in range(k)])
        for n in args.sizes:
            targets = [
                random_dfa(alphabet, n, seed=args.seed_base + 1000 * k + 10 * n + s, minimal=True)
                for s in range(args.seeds)
            ]
            for name, cls in (("L*", LStar), ("KV", KV), ("L#", LSharp)):
                ours = [run_nmrl_active(cls, t) for t in targets]
                theirs = []
                if args.aalpy_python:
                    algorithm = {LStar: "lstar", KV: "kv", LSharp: "lsharp"}[cls]
                    for t in targets:
                        job = {
                            "kind": "active",
                            "algorithm": algorithm,
                            "dfa": t.to_json(),
                            "repeat": 3,
                        }
                        theirs.append(run_aalpy(args.aalpy_python, job))
                        assert theirs[-1]["states"] == t.n_states
                states = mean([t.n_states for t in targets])
                print(
                    f"| {k} | {states:.1f} | {name} "
                    f"| {mean([r['words'] for r in ours]):.0f} "
                    f"| {mean([r['resets'] for r in ours]):.0f} "
                    f"| {mean([r['membership_queries'] for r in theirs]):.0f} "
                    f"| {mean([r['equivalence_queries'] for r in ours]):.1f} / "
                    f"{mean([r['equivalence_queries_resets'] for r in ours]):.1f} "
                    f"| {mean([r['equivalence_queries'] for r in theirs]):.1f} "
                    f"| {mean([r['seconds'] for r in ours]):.4f} / "
                    f"{mean([r['seconds_resets'] for r in ours]):.4f} "
                    f"| {mean([r['seconds'] for r in theirs]):.4f} |",
                    flush=True,
                )
    print()


ABBADINGO = {64: (4456, 3478, 2499, 1521), 128: (13894, 10723, 7553)}


def edsm_part(args: argparse.Namespace) -> None:
    print("## EDSM on Abbadingo-style problems\n")
    print(
        "| target | training words | nmrl solved | nmrl states (target) | nmrl s "
        f"| nmrl search={args.search} solved | search s | AALpy solved | AALpy s |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for n, sizes in ABBADINGO.items():
        for m in sizes:
            solved, states, targets, seconds = 0, [], [], []
            s_solved, s_seconds, s_runs = 0, [], 0
            a_solved, a_seconds, a_runs = 0, [], 0
            for seed in range(args.seeds):
                problem = abbadingo_problem(n, m, seed=seed)
                sample = problem.sample
                start = time.perf_counter()
                dfa = edsm(sample)
                seconds.append(time.perf_counter() - start)
                assert sample.inconsistency(dfa) is None
                solved += problem.accuracy(dfa) >= 0.99
                states.append(dfa.n_states)
                targets.append(problem.target.n_states)
                if n <= args.search_max_target:
                    start = time.perf_counter()
                    searched = edsm(sample, search=args.search)
                    s_seconds.append(time.perf_counter() - start)
                    assert sample.inconsistency(searched) is None
                    s_runs += 1
                    s_solved += problem.accuracy(searched) >= 0.99
                if args.aalpy_python and seed < args.aalpy_edsm:
                    job = {
                        "kind": "edsm",
                        "train": [[list(w), label] for w, label in problem.train],
                        "test": [[list(w), label] for w, label in problem.test],
                    }
                    result = run_aalpy(args.aalpy_python, job)
                    a_runs += 1
                    a_solved += result["accuracy"] >= 0.99
                    a_seconds.append(result["seconds"])
            aalpy = f"{a_solved}/{a_runs} | {mean(a_seconds):.1f}" if a_runs else "- | -"
            search = f"{s_solved}/{s_runs} | {mean(s_seconds):.1f}" if s_runs else "- | -"
            print(
                f"| {n} | {m} | {solved}/{args.seeds} "
                f"| {' '.join(f'{s}({t})' for s, t in zip(states, targets, strict=True))} "
                f"| {mean(seconds):.3f} | {search} | {aalpy} |",
                flush=True,
            )
    print()


def episodes_for_exact_edsm(dfa, reward: str, seed: int, horizon: int = 20) -> int | None:  # type: ignore[no-untyped-def]
    """Random play until EDSM on the stored traces returns exactly ``dfa``."""
    rng = np.random.default_rng(seed)
    store = TraceStore(dfa.alphabet)
    accepting = dfa.accepting
    episodes, checkpoint = 0, 16
    while episodes < 1 << 16:
        trace = rng.integers(0, len(dfa.alphabet), size=horizon)
        states = [dfa.initial]
        for a in trace.tolist():
            states.append(int(dfa.delta[states[-1], a]))
        store.add_indices(trace.tolist(), [reward if accepting[q] else None for q in states[1:]])
        episodes += 1
        if episodes == checkpoint:
            if edsm(store.sample(reward)) == dfa:
                return episodes
            checkpoint = int(checkpoint * 1.5)
    return None


def bandit_part(args: argparse.Namespace) -> None:
    print("## The paper's bandit rewards (4 arms)\n")
    print(
        "| spec | reward | states | L* words | L* resets | L* EQ | KV words | KV resets | KV EQ "
        "| EDSM episodes (median of seeds) |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for i in range(1, 5):
        spec = load_spec(f"bandit/reward{i}")
        for reward in spec.rewards.values():
            dfa = reward.dfa
            lstar = run_nmrl_active(LStar, dfa)
            kv = run_nmrl_active(KV, dfa)
            needed = [episodes_for_exact_edsm(dfa, reward.name, s) for s in range(args.seeds)]
            found = [e for e in needed if e is not None]
            median = f"{statistics.median(found):.0f}" if found else "-"
            print(
                f"| reward{i} | {reward.name} | {dfa.n_states} "
                f"| {lstar['words']} | {lstar['resets']} | {lstar['equivalence_queries']} "
                f"| {kv['words']} | {kv['resets']} | {kv['equivalence_queries']} "
                f"| {median} ({len(found)}/{len(needed)} exact) |",
                flush=True,
            )
    print()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--aalpy-python", help="a Python with aalpy installed")
    parser.add_argument("--seeds", type=int, default=5, help="targets or problems per row")
    parser.add_argument("--aalpy-edsm", type=int, default=1, help="AALpy EDSM runs per column")
    parser.add_argument("--sizes", type=int, nargs="+", default=[20, 50, 100, 200])
    parser.add_argument("--symbols", type=int, nargs="+", default=[2, 4, 8])
    parser.add_argument(
        "--seed-base", type=int, default=0, help="added to every random target's seed"
    )
    parser.add_argument("--search", type=int, default=8, help="EDSM search depth")
    parser.add_argument(
        "--search-max-target", type=int, default=64, help="run EDSM search up to this target size"
    )
    parser.add_argument("--parts", nargs="+", default=["active", "edsm", "bandit"])
    args = parser.parse_args()
    print(f"# nmrl learners benchmark: {platform.processor() or platform.machine()}, ", end="")
    print(f"Python {platform.python_version()}, {sys.argv[1:]}\n")
    warm_up()
    if "active" in args.parts:
        active_part(args)
    if "edsm" in args.parts:
        edsm_part(args)
    if "bandit" in args.parts:
        bandit_part(args)


if __name__ == "__main__":
    main()
