"""Large and hostile inputs: wall time and peak memory of one ``nmrl`` process each.

Usage::

    python benchmarks/large_inputs.py

Every case runs ``nmrl`` as a fresh process (start-up included) on a file
written into a scratch folder, and prints its exit status, wall time and
peak resident memory (from ``wait4``). The cases are the issue's: a 5 MB
one-line regex body, a 6 MB file of 180,000 small rewards (one body
repeated, and 18,000 distinct ones), a repetition and an LTLf formula whose
automata pass the state limit, the README's 30-``X`` example, ``/dev/zero``
and an Abbadingo header declaring 10^11 symbols.
"""

from __future__ import annotations

import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _cases(folder: Path) -> list[tuple[str, list[str]]]:
    def spec(name: str, text: str) -> str:
        path = folder / name
        path.write_text(text)
        return str(path)

    head = "alphabet events { a b }\n"
    one_line = spec("body-5mb.nmr", head + "reward r = 1 regex { " + "a " * 2_500_000 + "}\n")
    repeated = spec(
        "rewards-180k.nmr",
        head + "".join(f"reward r{i} = 1 regex {{ a b a }}\n" for i in range(180_000)),
    )
    words = [format(i, "b")[1:].replace("0", "a ").replace("1", "b ") for i in range(2, 18_002)]
    distinct = spec(
        "rewards-18k-distinct.nmr",
        head + "".join(f"reward r{i} = 1 regex {{ any* {w}}}\n" for i, w in enumerate(words)),
    )
    power = spec("power.nmr", head + "reward r = 1 regex { (a{10000}){10000} }\n")
    thirty = spec(
        "x30.nmr",
        "alphabet propositions { a b }\nreward r = 1 ltlf { F (a & " + "X " * 30 + "b) }\n",
    )
    huge_alphabet = folder / "alphabet.txt"
    huge_alphabet.write_text("1 100000000000\n1 1 0\n")
    return [
        ("5 MB one-line regex body", ["compile", one_line]),
        ("6 MB, 180,000 rewards, one body", ["compile", repeated]),
        ("18,000 rewards, all bodies distinct", ["compile", distinct]),
        ("(a{10000}){10000}", ["compile", power]),
        ("F (a & X^30 b), the README's example", ["compile", thirty]),
        ("/dev/zero", ["compile", "/dev/zero"]),
        ("Abbadingo header of 10^11 symbols", ["learn", "edsm", str(huge_alphabet)]),
    ]


def _measure(argv: list[str]) -> tuple[int, float, float]:
    start = time.perf_counter()
    process = subprocess.Popen(
        [sys.executable, "-m", "nmrl.cli", *argv],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    _, status, usage = os.wait4(process.pid, 0)
    seconds = time.perf_counter() - start
    process.returncode = os.waitstatus_to_exitcode(status)
    return process.returncode, seconds, usage.ru_maxrss / 1024


def main() -> None:
    print(f"# {platform.processor() or platform.machine()}, Python {platform.python_version()}")
    print("| input | exit | wall time | peak memory |")
    print("|---|---:|---:|---:|")
    with tempfile.TemporaryDirectory() as scratch:
        for name, argv in _cases(Path(scratch)):
            status, seconds, megabytes = _measure(argv)
            print(f"| {name} | {status} | {seconds:.2f} s | {megabytes:.0f} MB |", flush=True)


if __name__ == "__main__":
    main()
