"""Compile LTLf formulas with Spot; run with a Python that has the `spottl` wheel.

Reads {"formula": ..., "props": [...], "repeat": k} on standard input and
prints {"seconds": ..., "states": ...} (states without the rejecting sink):
timed by the same rule as nmrl (``timing.py``).
"""

import json
import sys

import spot
from timing import best_time

job = json.load(sys.stdin)
result = {}


def run() -> None:
    # Spot's LTLf X is the weak next; X[!] is the strong next of nmrl and ltlf2dfa.
    ltl = spot.from_ltlf(spot.formula(job["formula"].replace("X ", "X[!] ")))
    aut = spot.translate(ltl, "deterministic", "sbacc")
    result["states"] = spot.to_finite(aut).num_states()


seconds = best_time(run, job.get("repeat", 1))
print(json.dumps({"seconds": seconds, "states": result["states"]}))
