"""Compile LTLf formulas with ltlf2dfa (MONA); run with a Python that has ltlf2dfa.

Reads {"formula": ..., "props": [...], "repeat": k} on standard input and
prints {"seconds": ..., "states": ...} (MONA's states, its extra initial state
included), timed by the same rule as nmrl (``timing.py``).
"""

import json
import re
import sys

from ltlf2dfa.parser.ltlf import LTLfParser
from timing import best_time

job = json.load(sys.stdin)
formula = job["formula"].replace("!X true", "last").replace("(X true)", "!last")
result = {}


def run() -> None:
    result["dot"] = LTLfParser()(formula).to_dfa()


best = best_time(run, job.get("repeat", 1))
dot = result["dot"]
states = {int(m) for m in re.findall(r"^\s*(\d+)\s*(?:\[|;|->)", dot, flags=re.M)}
print(json.dumps({"seconds": best, "states": len(states)}))
