"""Compile-time benchmark: nmrl against Spot and ltlf2dfa on growing formula families.

Usage::

    python benchmarks/compile.py                      # nmrl only
    python benchmarks/compile.py --max-n 12 \\
        --spot-python /tmp/bench-spot/bin/python \\
        --ltlf2dfa-python /tmp/bench-ltlf2dfa/bin/python

The competitors are installed in their own virtual environments, never in
nmrl's (see benchmarks/RESULTS.md for the commands). For each family and
n = 1..max-n it prints the compile time (the same rule for every tool: the best of
``--repeat`` runs, or of as many as fit in half a second, and one run past a second) and the number of states: nmrl's minimal complete DFA, Spot's
DFA (no rejecting sink) and MONA's DFA via ltlf2dfa (an extra initial state,
since MONA's automaton also reads the empty trace). A family stops at the
first n where a tool exceeds ``--timeout`` seconds.

Start-up is excluded for every tool: the competitors are timed inside their
own process after import, and nmrl after :func:`nmrl.automata.load_kernels`.
The one-off cost of that call in a fresh process (loading numba and the
compiled kernels) is measured and printed first.
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from families import FAMILIES

sys.path.insert(0, str(Path(__file__).resolve().parent / "competitors"))
from timing import best_time

from nmrl.automata import Alphabet, load_kernels
from nmrl.spec import compile_body, parse_body

HERE = Path(__file__).resolve().parent


def time_nmrl(text: str, language: str, props: list[str], repeat: int) -> tuple[float, int]:
    """Best time of ``repeat`` runs (see ``competitors/timing.py`` for the rule)."""
    alphabet = Alphabet.propositions(props)
    states = 0

    def run() -> None:
        nonlocal states
        dfa = compile_body(parse_body(text, language), language, alphabet)  # type: ignore[arg-type]
        states = dfa.n_states

    return best_time(run, repeat), states


def kernel_load_seconds() -> float:
    """Seconds for ``load_kernels()`` in a fresh process (numba import included)."""
    code = (
        "import time, nmrl.automata as a; t = time.perf_counter(); a.load_kernels(); "
        "print(time.perf_counter() - t)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def time_external(
    python: str, script: str, text: str, props: list[str], timeout: float, repeat: int
) -> tuple[float | None, int | None]:
    job = json.dumps({"formula": text, "props": props, "repeat": repeat})
    try:
        proc = subprocess.run(
            [python, str(HERE / "competitors" / script)],
            input=job,
            capture_output=True,
            text=True,
            timeout=timeout,
        )
    except subprocess.TimeoutExpired:
        return None, None
    if proc.returncode != 0:
        sys.stderr.write(f"{script} failed on {text!r}:\n{proc.stderr[-2000:]}\n")
        return None, None
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    return float(result["seconds"]), int(result["states"])


def fmt(seconds: float | None) -> str:
    if seconds is None:
        return "timeout"
    if seconds < 0.01:
        return f"{seconds * 1000:.2f} ms"
    return f"{seconds * 1000:.1f} ms" if seconds < 1 else f"{seconds:.2f} s"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--max-n", type=int, default=12)
    parser.add_argument("--families", nargs="*", default=[f.name for f in FAMILIES])
    parser.add_argument("--spot-python")
    parser.add_argument("--ltlf2dfa-python")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--timeout", type=float, default=300.0)
    args = parser.parse_args()

    print(
        f"# machine: {platform.machine()}, {platform.processor() or 'cpu'}, Python {platform.python_version()}"
    )
    print(f"# nmrl: load_kernels() in a fresh process takes {kernel_load_seconds():.2f} s")
    load_kernels()
    header = "| family | n | nmrl | states | Spot | states | ltlf2dfa | states |"
    print(header)
    print("|" + "---|" * 8)
    for family in FAMILIES:
        if family.name not in args.families:
            continue
        stopped = {"nmrl": False, "spot": False, "ltlf2dfa": False}
        for n in range(1, args.max_n + 1):
            text, props = family.make(n)
            ours: tuple[float | None, int | None] = (None, None)
            if not stopped["nmrl"]:
                ours = time_nmrl(text, family.language, props, args.repeat)
                stopped["nmrl"] = ours[0] is not None and ours[0] > args.timeout
            spot: tuple[float | None, int | None] = (None, None)
            mona: tuple[float | None, int | None] = (None, None)
            if family.language == "ltlf":
                if args.spot_python and not stopped["spot"]:
                    spot = time_external(
                        args.spot_python, "spot_compile.py", text, props, args.timeout, args.repeat
                    )
                    stopped["spot"] = spot[0] is None
                if args.ltlf2dfa_python and not stopped["ltlf2dfa"]:
                    mona = time_external(
                        args.ltlf2dfa_python,
                        "ltlf2dfa_compile.py",
                        text,
                        props,
                        args.timeout,
                        args.repeat,
                    )
                    stopped["ltlf2dfa"] = mona[0] is None
            cells = [family.name, str(n), fmt(ours[0]), str(ours[1])]
            for tool, result in (("spot", spot), ("ltlf2dfa", mona)):
                ran = family.language == "ltlf" and getattr(args, f"{tool}_python")
                cells += [
                    fmt(result[0]) if ran else "-",
                    str(result[1]) if result[1] is not None else "-",
                ]
            print("| " + " | ".join(cells) + " |", flush=True)
            if all(stopped.values()):
                break


if __name__ == "__main__":
    main()
