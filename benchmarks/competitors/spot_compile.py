"""Compile LTLf formulas with Spot; run with a Python that has the `spottl` wheel.

Reads {"formula": ..., "props": [...], "repeat": k} on standard input and
prints {"seconds": ..., "states": ...} (states without the rejecting sink):
the best of k runs, stopping after the first run over a second, as for nmrl.
"""

import json
import sys
import time

import spot

job = json.load(sys.stdin)
best = float("inf")
for _ in range(job.get("repeat", 1)):
    start = time.perf_counter()
    # Spot's LTLf X is the weak next; X[!] is the strong next of nmrl and ltlf2dfa.
    ltl = spot.from_ltlf(spot.formula(job["formula"].replace("X ", "X[!] ")))
    aut = spot.translate(ltl, "deterministic", "sbacc")
    aut = spot.to_finite(aut)
    best = min(best, time.perf_counter() - start)
    if best > 1.0:
        break
print(json.dumps({"seconds": best, "states": aut.num_states()}))
