"""The ``nmrl`` command.

Every error in the user's input (a spec, a trace, a file) is reported as one
message on standard error and exit status 2, never as a traceback.
"""

from __future__ import annotations

import argparse
import json
import re
import signal
import sys
import time
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

from nmrl import __version__
from nmrl._files import (
    DEFAULT_MAX_INPUT_BYTES,
    input_limit,
    parse_json,
    parse_size,
    read_input,
    write_atomically,
)
from nmrl._limits import DEFAULT_MAX_STATES
from nmrl._resources import data_dir
from nmrl.errors import FormatError, NmrlError, SpecError, SpecFileError, SpecWarning, shorten

if TYPE_CHECKING:  # the commands import them when they run: --help needs neither numpy nor lark
    from nmrl.automata import DFA, Alphabet, RewardMachine
    from nmrl.spec import Spec

_ACTIVE_LEARNERS = ("lstar", "kv", "lsharp")
_LEARNERS = (*_ACTIVE_LEARNERS, "edsm", "rpni")

__all__ = ["main", "parse_trace"]

_TOKEN = re.compile(r"\{[^{}]*\}|[^\s{}]+|[{}]")


def parse_trace(text: str, alphabet: Alphabet) -> list[int]:
    """Symbol indices of a trace written on the command line.

    Symbols are separated by whitespace. An events alphabet takes event
    names; a propositions alphabet takes sets such as ``{p,q}`` or ``{}``, or a
    bare name for a one-proposition set.

    Raises
    ------
    FormatError
        If a symbol is not in the alphabet; the message gives its position.

    Examples
    --------
    >>> from nmrl.automata import Alphabet
    >>> parse_trace("a1 a3", Alphabet.events(["a1", "a2", "a3"]))
    [0, 2]
    >>> parse_trace("{p,q} {} q", Alphabet.propositions(["p", "q"]))
    [3, 0, 2]
    """
    indices: list[int] = []
    for number, match in enumerate(_TOKEN.finditer(text), start=1):
        token = match.group()
        where = f"trace symbol {number} (column {match.start() + 1})"
        if token.startswith("{"):
            if alphabet.kind == "events":
                raise FormatError(
                    f"{shorten(token, 40)!r} is a set of propositions, but the alphabet is of "
                    "events: write the event's name alone",
                    where=where,
                )
            if not token.endswith("}") or len(token) < 2:
                raise FormatError(f"unbalanced brace in {shorten(token, 40)!r}", where=where)
            parts = [p for p in re.split(r"[\s,]+", token[1:-1].strip()) if p]
            symbol: object = frozenset(parts)
        else:
            symbol = token if alphabet.kind == "events" else frozenset((token,))
        try:
            indices.append(alphabet.index(symbol))  # type: ignore[arg-type]
        except NmrlError as exc:
            raise FormatError(str(exc), where=where) from None
    return indices


def _spec_files(arguments: Sequence[str]) -> list[str]:
    """Expand folders (and the shipped ``specs`` folder's subfolders) into spec files."""
    files: list[str] = []
    for argument in arguments:
        if argument == "":
            raise SpecFileError("the spec's name is empty", filename="''")
        path = Path(argument)
        folder = path if path.is_dir() else None
        if folder is None and not path.exists():
            shipped = data_dir("specs") / path.as_posix().removeprefix("specs").lstrip("/")
            if shipped.is_dir():
                folder = shipped
        if folder is not None:
            found = sorted(folder.rglob("*.nmr"))
            if not found:
                raise SpecFileError("the folder holds no .nmr spec file", filename=argument)
            files.extend(str(p) for p in found)
        else:
            files.append(argument)
    return files


def _write_table(out: TextIO, dfa: DFA) -> None:
    ab = dfa.alphabet
    labels = [ab.display(i) for i in range(len(ab))]
    width = max([len(str(dfa.n_states - 1)), *map(len, labels)]) + 1
    out.write("      state" + "".join(label.rjust(width) for label in labels) + "\n")
    for q, row in enumerate(dfa.delta.tolist()):
        mark = ("->" if q == dfa.initial else "  ") + ("*" if dfa.accepting[q] else " ")
        out.write(f"    {mark} {q:>4}" + "".join(str(t).rjust(width) for t in row) + "\n")


def _summary(out: TextIO, name: str, spec: Spec, table: bool) -> None:
    ab = spec.alphabet
    out.write(
        f"{name}: alphabet {ab.kind} {{{' '.join(ab.names)}}} ({len(ab)} symbols), "
        f"{len(spec.rewards)} reward(s)\n"
    )
    for reward in spec.rewards.values():
        dfa = reward.dfa
        out.write(
            f"  reward {reward.name} = {reward.value:g} ({reward.language}): "
            f"{dfa.n_states} states, {len(dfa.accepting_states)} accepting\n"
        )
        if table:
            _write_table(out, dfa)


def _at_least(low: int) -> Any:
    """An argparse type: an integer of at least ``low`` (argparse reports others, exit 2)."""

    def convert(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"must be at least {low}, not {value}")
        return value

    return convert


def _size(text: str) -> int:
    try:
        return parse_size(text)
    except FormatError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def _machine_summary(out: TextIO, name: str, machine: RewardMachine) -> None:
    ab = machine.alphabet
    minimal = machine.minimize()
    types = ", ".join(f"{n} = {v:g}" for n, v in zip(machine.names, machine.values, strict=True))
    out.write(
        f"{name}: reward machine over {ab.kind} {{{' '.join(ab.names)}}} ({len(ab)} symbols), "
        f"{machine.n_states} states ({minimal.n_states} minimal, "
        f"{int(minimal.terminal.sum())} terminal); reward types: {types or 'none'}\n"
    )


def _machine_formats(
    args: argparse.Namespace, out: TextIO, name: str, machine: RewardMachine
) -> None:
    """Write a machine (a machine file's, or a spec's rewards as one) as --format asks."""
    from nmrl.spec import machine_text, nmr_machine_text

    if args.format == "nmr":
        out.write(nmr_machine_text(machine.minimize()))
    elif args.format == "task":
        out.write(machine_text(machine.minimize()))
    elif args.format in ("summary", "table"):
        _machine_summary(out, name, machine)
        if args.format == "table":
            out.write(nmr_machine_text(machine.minimize()))
    else:
        raise FormatError(
            f"--format {args.format} is for specs' DFAs; a reward machine is written with "
            "--format summary, table, nmr or task",
            where=name,
        )


def _cmd_compile(args: argparse.Namespace, out: TextIO) -> int:
    from nmrl.spec import load_machine, load_spec, names_machine

    files = _spec_files(args.spec)
    limit = args.max_states
    machines = [name for name in files if names_machine(name)]
    for name in machines:
        if args.reward is not None:
            raise FormatError(
                "--reward selects a spec's reward; this is a reward machine", where=name
            )
        _machine_formats(args, out, name, load_machine(name))
    files = [name for name in files if name not in machines]
    specs = [(name, load_spec(name, max_states=limit, syntax=args.syntax)) for name in files]
    if args.format in ("nmr", "task"):
        from nmrl.automata import RewardMachine
        from nmrl.envs.wrappers import joint_of

        for name, spec in specs:
            if args.reward is not None and args.reward not in spec.rewards:
                raise FormatError(
                    f"no reward {args.reward!r} (rewards: {', '.join(spec.rewards)})", where=name
                )
            _machine_formats(args, out, name, RewardMachine.from_joint(joint_of(spec)))
        return 0
    for name, spec in specs:
        if args.reward is not None and args.reward not in spec.rewards:
            raise FormatError(
                f"no reward {args.reward!r} (rewards: {', '.join(spec.rewards)})", where=name
            )
    selected = [
        (name, spec, [r for r in spec.rewards.values() if args.reward in (None, r.name)])
        for name, spec in specs
    ]
    if args.format in ("summary", "table"):
        for name, spec, _ in selected:
            _summary(out, name, spec, table=args.format == "table")
    elif args.format == "json":
        documents = []
        for name, spec, rewards in selected:
            document = spec.to_json()
            document["rewards"] = [d for d in document["rewards"] if d["name"] in
                                   {r.name for r in rewards}]  # fmt: skip
            if len(selected) > 1:
                document = {"file": name, **document}
            documents.append(document)
        payload = documents[0] if len(documents) == 1 else documents
        out.write(json.dumps(payload, indent=2) + "\n")
    elif args.format == "hoa":
        from nmrl.spec.hoa import hoa_text

        for _, _, rewards in selected:
            for reward in rewards:
                out.write(hoa_text(reward.dfa, name=reward.name))
    elif args.format == "regex":
        from nmrl.spec.decompile import dfa_regex

        for _, _, rewards in selected:
            for reward in rewards:
                out.write(f"{reward.name}: {dfa_regex(reward.dfa)}\n")
    else:
        for _, _, rewards in selected:
            for reward in rewards:
                out.write(reward.dfa.to_dot(name=reward.name))
    return 0


def _cmd_agents(args: argparse.Namespace, out: TextIO) -> int:
    import dataclasses

    from nmrl.agents.registry import AGENTS, kind_of

    if args.name is None:
        for name in AGENTS:
            kind = kind_of(name)
            out.write(f"{name:<18} {kind.algorithm.name} x {kind.source.name}\n")
        return 0
    kind = kind_of(args.name)
    out.write(f"{kind.name}: the RL algorithm {kind.algorithm.name}, ")
    out.write(f"the automaton source {kind.source.name}\n")
    titles = ("exploration", kind.algorithm.name, kind.source.name)
    for title, part in zip(titles, kind.parts, strict=True):
        options = dataclasses.fields(part)
        if not options:
            continue
        out.write(f"{title} options:\n")
        for option in options:
            kind_name = str(option.type).replace("typing.", "")
            out.write(f"  {option.name} = {option.default!r}  ({kind_name})\n")
    return 0


def _machine_paid(
    machine: RewardMachine, indices: Sequence[int]
) -> tuple[list[tuple[int, str, float]], int | None]:
    """Every (step, reward type, value) a machine pays along a trace, and the
    step at which it ends the episode (None if it does not)."""
    paid = []
    u = machine.initial
    for t, i in enumerate(indices, start=1):
        bits = int(machine.fired[u, i])
        types = zip(machine.names, machine.values, strict=True)
        paid += [(t, n, v) for j, (n, v) in enumerate(types) if bits >> j & 1]
        u = int(machine.delta[u, i])
        if machine.terminal[u]:
            return paid, t
    return paid, None


def _cmd_check(args: argparse.Namespace, out: TextIO) -> int:
    from nmrl.spec import load_machine, load_spec, names_machine

    ended: int | None = None
    if names_machine(args.spec):
        machine = load_machine(args.spec)
        alphabet = machine.alphabet
        indices = parse_trace(args.trace, alphabet)
        paid, ended = _machine_paid(machine, indices)
    else:
        spec = load_spec(args.spec, max_states=args.max_states, syntax=args.syntax)
        alphabet = spec.alphabet
        indices = parse_trace(args.trace, alphabet)
        paid = spec.paid(alphabet.decode(indices))
    by_step: dict[int, list[str]] = {}
    for step, name, value in paid:
        by_step.setdefault(step, []).append(f"{name} (+{value:g})")
    if args.format == "json":
        rows: list[dict[str, Any]] = [
            {"step": t, "symbol": alphabet.to_json()[i], "paid": [
                n for s, n, _ in paid if s == t]}
            for t, i in enumerate(indices, start=1)
        ]  # fmt: skip
        if ended is not None:
            rows[ended - 1]["ends"] = True
        out.write(json.dumps(rows, indent=2) + "\n")
        return 0
    width = max([len("symbol"), *(len(alphabet.display(i)) for i in indices)])
    out.write(f"step  {'symbol'.ljust(width)}  paid\n")
    for t, i in enumerate(indices, start=1):
        rewards = ", ".join(by_step.get(t, [])) or "-"
        if t == ended:
            rewards += " (the machine's episode ends)"
        out.write(f"{t:>4}  {alphabet.display(i).ljust(width)}  {rewards}\n")
    total = sum(value for _, _, value in paid)
    out.write(f"total {total:g} over {len(indices)} step(s)\n")
    return 0


def _read_dfa(path: str) -> DFA:
    """A DFA from a JSON file (a DFA document, or the output of ``nmrl learn``) or a
    ``.hoa`` file."""
    from nmrl.automata import DFA

    if path.endswith(".hoa"):
        from nmrl.spec.hoa import load_hoa

        return load_hoa(path)
    data = parse_json(read_input(path, what="DFA file"), where=path)
    if isinstance(data, dict) and "dfa" in data:
        data = data["dfa"]
    try:
        return DFA.from_json(data)
    except FormatError as err:
        raise FormatError(
            err.message, where=f"{path}: {err.where}" if err.where else path
        ) from None


def _target(args: argparse.Namespace) -> DFA:
    """The target of an active learner: a DFA JSON or HOA file, or one reward of a spec."""
    if args.target.endswith((".json", ".hoa")):
        if args.reward is not None:
            raise FormatError("--reward applies to a spec target, not a DFA file")
        return _read_dfa(args.target)
    from nmrl.spec import load_spec

    spec = load_spec(args.target)
    if args.reward is None:
        if len(spec.rewards) != 1:
            raise FormatError(
                f"the spec has {len(spec.rewards)} rewards: choose one with --reward "
                f"({', '.join(spec.rewards)})",
                where=args.target,
            )
        return next(iter(spec.rewards.values())).dfa
    if args.reward not in spec.rewards:
        raise FormatError(
            f"no reward {args.reward!r} (rewards: {', '.join(spec.rewards)})", where=args.target
        )
    return spec.rewards[args.reward].dfa


def _cmd_learn(args: argparse.Namespace, out: TextIO) -> int:
    from nmrl.learn import (
        KV,
        DFATeacher,
        LSharp,
        LStar,
        TraceStore,
        abbadingo_sample,
        edsm,
        learn,
        read_abbadingo,
        rpni,
    )

    stats: dict[str, object] = {"algorithm": args.algorithm}
    if args.algorithm in _ACTIVE_LEARNERS:
        if args.target is None or args.sample is not None:
            raise FormatError(f"'learn {args.algorithm}' takes --target, not a sample file")
        target = _target(args)
        store = TraceStore(target.alphabet) if args.prefix_answers else None
        learner_class = {"lstar": LStar, "kv": KV, "lsharp": LSharp}[args.algorithm]
        learner = learner_class(target.alphabet, store=store, reward="target")
        start = time.perf_counter()
        dfa = learn(learner, DFATeacher(target, store=store))
        seconds = time.perf_counter() - start
        stats.update(learner.stats.to_dict())
        stats["target_states"] = target.minimize().n_states
    else:
        if args.sample is None or args.target is not None:
            raise FormatError(f"'learn {args.algorithm}' takes a sample file, not --target")
        if args.search and args.algorithm != "edsm":
            raise FormatError("--search applies to edsm only")
        alphabet, rows = read_abbadingo(args.sample)
        sample = abbadingo_sample(alphabet, rows)
        start = time.perf_counter()
        merging = {
            "max_hypothesis_states": args.max_hypothesis_states,
            "retries": args.retries,
            "unseen": args.unseen,
            "consistent_states": args.consistent_states,
        }
        if args.algorithm == "edsm":
            dfa = edsm(sample, search=args.search, **merging)
        else:
            dfa = rpni(sample, **merging)
        seconds = time.perf_counter() - start
        stats["words"] = len(sample)
    stats["states"] = dfa.n_states
    stats["seconds"] = round(seconds, 6)
    document = {"stats": stats, "dfa": dfa.to_json()}
    text = json.dumps(document, indent=2) + "\n"
    if args.out is not None:
        write_atomically(args.out, text)
    if args.format == "json":
        out.write(text)
    else:
        out.write(
            f"learned {dfa.n_states} states with {args.algorithm} in {seconds:.3f} s"
            + (f", written to {args.out}" if args.out else "")
            + "\n"
        )
        for key, value in stats.items():
            if key not in ("algorithm", "states", "seconds"):
                out.write(f"  {key.replace('_', ' ')}: {value}\n")
        _write_table(out, dfa)
    return 0


def _cmd_decompile(args: argparse.Namespace, out: TextIO) -> int:
    from nmrl.spec.decompile import dfa_regex

    dfa = _read_dfa(args.dfa)
    if args.ppltl:
        from nmrl.spec.decompile import dfa_ppltl

        formula = dfa_ppltl(dfa)
        if formula is None:
            raise FormatError("no pure-past formula of the shapes tried", where=args.dfa)
        out.write(formula + "\n")
        return 0
    out.write(dfa_regex(dfa) + "\n")
    return 0


def _cmd_classify(args: argparse.Namespace, out: TextIO) -> int:
    from nmrl.learn import read_abbadingo

    dfa = _read_dfa(args.dfa)
    alphabet, rows = read_abbadingo(args.words)
    if alphabet != dfa.alphabet:
        raise FormatError(
            f"the words have {len(alphabet)} symbols but the DFA's alphabet is "
            f"{dfa.alphabet.to_json()}",
            where=args.words,
        )
    labels = [int(dfa.accepts(word)) for word, _ in rows]
    if not args.accuracy:
        out.write("".join(f"{label}\n" for label in labels))
        return 0
    known = [(mine, given) for mine, (_, given) in zip(labels, rows, strict=True) if given >= 0]
    if not known:
        raise FormatError("no word of the file is labelled 0 or 1", where=args.words)
    right = sum(mine == given for mine, given in known)
    out.write(f"accuracy {right / len(known):.4f}: {right} of {len(known)} labelled words\n")
    return 0


def _cmd_abbadingo(args: argparse.Namespace, out: TextIO) -> int:
    from nmrl.learn import abbadingo_problem, write_abbadingo

    problem = abbadingo_problem(
        args.states, args.words, n_test=args.test_words, k=args.symbols, seed=args.seed
    )
    folder = Path(args.out)
    alphabet = problem.target.alphabet
    files = {
        "train.txt": write_abbadingo(alphabet, problem.train),
        "test.txt": write_abbadingo(alphabet, problem.test),
        "target.json": json.dumps(problem.target.to_json(), indent=2) + "\n",
    }
    for name, text in files.items():
        write_atomically(folder / name, text)
    out.write(
        f"a target of {problem.target.n_states} states over {len(alphabet)} symbols; "
        f"{len(problem.train)} training words in {folder / 'train.txt'}, "
        f"{len(problem.test)} test words in {folder / 'test.txt'}, the target in "
        f"{folder / 'target.json'}\n"
    )
    return 0


def _cmd_specs(args: argparse.Namespace, out: TextIO) -> int:
    from nmrl.spec import builtin_specs

    for name in builtin_specs():
        out.write(name + "\n")
    return 0


class _Progress:
    """The sweep's progress: a bar on a terminal (with tqdm), one line per run otherwise."""

    def __init__(self, stream: TextIO) -> None:
        self.stream = stream
        self.bar: Any = None
        self.steps = 0
        self.start_time = time.perf_counter()

    def start(self, total: int, done: int) -> None:
        self.total, self.done = total, done
        self.stream.write(f"nmrl: {total} runs in the sweep, {done} already done\n")
        if self.stream.isatty():
            try:
                from tqdm import tqdm
            except ImportError:
                return
            self.bar = tqdm(total=total, initial=done, unit="run", file=self.stream,
                            dynamic_ncols=True)  # fmt: skip

    def finished(self, result: dict[str, Any]) -> None:
        self.done += 1
        plan, last = result["plan"], result["rows"][-1]
        self.steps += last["agent_steps"]
        rate = self.steps / max(time.perf_counter() - self.start_time, 1e-9)
        if self.bar is not None:
            self.bar.set_postfix_str(f"{rate / 1e3:,.0f}k steps/s", refresh=False)
            self.bar.update(1)
            return
        self.stream.write(
            f"[{self.done}/{self.total}] {plan['task']} {plan['agent']} run {plan['run']}: "
            f"normalised value {last['normalised']:.3f}, {result['seconds']:.1f} s "
            f"({rate / 1e3:,.0f}k steps/s overall)\n"
        )
        self.stream.flush()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def _cmd_run(args: argparse.Namespace, out: TextIO) -> int:
    from nmrl.experiments import load_config, plans, run_sweep
    from nmrl.experiments.runner import folder_config

    config = load_config(args.config, quick=args.quick)
    folder = Path(args.out) if args.out else Path("results") / (
        config.name + ("-quick" if args.quick else ""))  # fmt: skip
    if args.check:
        if folder.is_dir():
            folder_config(folder, config)  # refuses a folder of another protocol
        grid = plans(config)
        out.write(
            f"{args.config}: valid; {len(config.tasks)} tasks x {len(config.agents)} agents x "
            f"{config.runs} runs = {len(grid)} runs of {config.steps:,} steps, into {folder}\n"
        )
        return 0
    first = args.runs
    progress = _Progress(sys.stderr)
    # A job scheduler's SIGTERM stops the sweep as Ctrl-C does: workers stopped,
    # finished runs kept, results.csv written.
    previous = signal.signal(signal.SIGTERM, _interrupt)
    try:
        summary = run_sweep(
            config,
            folder,
            backend=args.backend,
            workers=args.workers,
            scheduler=args.scheduler,
            progress=progress,
            only=None if first is None else (lambda plan: plan.run < first),
        )
    except KeyboardInterrupt:
        progress.close()
        sys.stderr.write(
            f"nmrl: interrupted; the finished runs are saved in {folder}: "
            "run the same command again to resume\n"
        )
        return 130
    finally:
        signal.signal(signal.SIGTERM, previous)
    progress.close()
    out.write(
        f"{summary.ran} runs done in {summary.seconds:.0f} s ({summary.skipped} were "
        f"already done); results in {folder / 'results.csv'}\n"
    )
    for name, error in summary.failed:
        sys.stderr.write(f"nmrl: run {name} failed: {error}\n")
    if summary.failed:
        sys.stderr.write(
            f"nmrl: {len(summary.failed)} runs failed (the others are saved; the "
            f"tracebacks are in {folder / 'failed'}); running the same command again "
            "retries them\n"
        )
        return 1
    if not args.no_report:
        report = _make_report(folder)
        out.write(f"report: {report.markdown} (figures: "
                  f"{', '.join(str(p) for p in report.figures)})\n")  # fmt: skip
    return 0


def _make_report(folder: Path) -> Any:
    from nmrl.experiments.report import write_report

    return write_report(folder)


def _cmd_report(args: argparse.Namespace, out: TextIO) -> int:
    report = _make_report(Path(args.results))
    out.write(Path(report.table).read_text())
    out.write(
        f"figures: {', '.join(str(p) for p in report.figures)}\n"
        f"pages: {report.markdown}, {report.html}\n"
    )
    return 0


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="nmrl", description="Reinforcement learning with non-Markovian rewards."
    )
    parser.add_argument("--version", action="version", version=f"nmrl {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    reads = argparse.ArgumentParser(add_help=False)
    reads.add_argument(
        "--max-input-size",
        type=_size,
        metavar="SIZE",
        help="refuse input files larger than this, such as 200M or 2G (default: "
        f"{DEFAULT_MAX_INPUT_BYTES >> 20}M)",
    )

    compile_ = commands.add_parser(
        "compile",
        parents=[reads],
        help="compile spec files to minimal DFAs (and reward machines to minimal machines)",
        description="Compile spec files (paths, folders or shipped spec names) to minimal DFAs, "
        "and reward machine files to minimal machines.",
    )
    compile_.add_argument("spec", nargs="+", help="spec file, folder of specs, or shipped name")
    compile_.add_argument(
        "--format",
        choices=("summary", "table", "json", "dot", "hoa", "regex", "nmr", "task"),
        default="summary",
        help="summary (default): each reward and its DFA size; table: also the "
        "transition tables; json: the DFAs; dot: Graphviz drawings; hoa: the DFAs in the "
        "Hanoi Omega-Automata format, as Spot writes finite automata; regex: each DFA as a "
        "regular expression (nmrl decompile); nmr: the rewards as "
        "one minimal reward machine in nmrl's syntax; task: the same in the reward-machine "
        "benchmarks' task-file format. Reward machine files (.txt task files, .nmr "
        "machines) are compiled too: summary, table, nmr or task",
    )
    compile_.add_argument("--reward", help="only this reward")
    compile_.add_argument("--syntax", **_SYNTAX)
    compile_.add_argument("--max-states", type=_at_least(1), help=_MAX_STATES_HELP)
    compile_.set_defaults(run=_cmd_compile)

    check = commands.add_parser(
        "check",
        parents=[reads],
        help="show which rewards a trace is paid",
        description="Run a trace through a spec and show the rewards paid at each step.",
    )
    check.add_argument("spec", help="spec file or shipped spec name")
    check.add_argument(
        "--trace",
        required=True,
        help='whitespace-separated symbols: "a1 a1 a3" or, for propositions, "{p,q} {} p"',
    )
    check.add_argument("--format", choices=("text", "json"), default="text")
    check.add_argument("--max-states", type=_at_least(1), help=_MAX_STATES_HELP)
    check.add_argument("--syntax", **_SYNTAX)
    check.set_defaults(run=_cmd_check)

    agents = commands.add_parser(
        "agents",
        help="list the agents, or one agent's options",
        description="List the agents (an RL algorithm and an automaton source), or the "
        "options of one agent with their defaults, as configs and nmrl.agents.make take them.",
    )
    agents.add_argument("name", nargs="?", help="an agent, such as rmax+edsm")
    agents.set_defaults(run=_cmd_agents)

    learn_ = commands.add_parser(
        "learn",
        parents=[reads],
        help="learn a DFA with L*, Kearns-Vazirani, L#, EDSM or RPNI",
        description="Learn a DFA: actively (lstar, kv, lsharp) from a target that answers queries, "
        "or passively (edsm, rpni) from an Abbadingo-format sample.",
    )
    learn_.add_argument("algorithm", choices=_LEARNERS)
    learn_.add_argument("sample", nargs="?", help="edsm, rpni: the Abbadingo training file")
    learn_.add_argument(
        "--target",
        help="lstar, kv, lsharp: the target, a DFA JSON or HOA (.hoa) file or a spec (with "
        "--reward)",
    )
    learn_.add_argument("--reward", help="the reward of a spec target")
    learn_.add_argument(
        "--prefix-answers",
        action="store_true",
        help="lstar, kv, lsharp: each membership query also labels the word's prefixes, as an "
        "episode would (counts queries as resets)",
    )
    learn_.add_argument(
        "--max-hypothesis-states",
        type=_at_least(1),
        help="edsm, rpni: fail beyond this many states",
    )
    learn_.add_argument(
        "--retries", type=_at_least(0), default=0, help="edsm, rpni: halve the negatives this often"
    )
    learn_.add_argument(
        "--consistent-states",
        type=_at_least(1),
        help="edsm, rpni: if a retry's DFA labels a left-out negative wrongly, learn from every "
        "word with up to this many states instead",
    )
    learn_.add_argument("--unseen", choices=("sink", "self-loop"), default="sink")
    learn_.add_argument(
        "--search",
        type=_at_least(0),
        default=0,
        help="edsm: also try other choices at the first SEARCH merge decisions (slower, "
        "solves sparser samples)",
    )
    learn_.add_argument("--out", help="also write the DFA and statistics (JSON) to this file")
    learn_.add_argument("--format", choices=("text", "json"), default="text")
    learn_.set_defaults(run=_cmd_learn)

    decompile = commands.add_parser(
        "decompile",
        parents=[reads],
        help="write a DFA as a regular expression",
        description="Write a DFA (a DFA JSON file, the output of 'nmrl learn', or a .hoa "
        "file) as a regular expression in nmrl's regex syntax, which compiles back to it.",
    )
    decompile.add_argument("dfa", help="a DFA JSON file, 'nmrl learn' output, or a .hoa file")
    decompile.add_argument(
        "--ppltl",
        action="store_true",
        help="a pure-past LTL formula instead, where one of the shapes tried fits (exit 2 if "
        "none does)",
    )
    decompile.set_defaults(run=_cmd_decompile)

    classify = commands.add_parser(
        "classify",
        parents=[reads],
        help="label words with a DFA",
        description="Print 1 or 0 for each word of an Abbadingo file: whether the DFA accepts "
        "it (the file's labels are ignored), or with --accuracy how many labels it matches.",
    )
    classify.add_argument("dfa", help="a DFA JSON file (or the output of 'nmrl learn'), or .hoa")
    classify.add_argument("words", help="an Abbadingo-format file")
    classify.add_argument(
        "--accuracy",
        action="store_true",
        help="instead, print the fraction of the file's labelled words (1 or 0) that the "
        "DFA labels the same",
    )
    classify.set_defaults(run=_cmd_classify)

    abbadingo = commands.add_parser(
        "abbadingo",
        help="draw an Abbadingo-style learning problem",
        description="Draw a random target DFA of about STATES states and disjoint training "
        "and test words, labelled by it, as in the Abbadingo One competition; write "
        "OUT/train.txt, OUT/test.txt (Abbadingo format) and OUT/target.json.",
    )
    abbadingo.add_argument("states", type=_at_least(2), help="the nominal target size")
    abbadingo.add_argument(
        "--words", type=_at_least(1), default=1000, help="training words (default: 1000)"
    )
    abbadingo.add_argument(
        "--test-words", type=_at_least(0), default=1800, help="test words (default: 1800)"
    )
    abbadingo.add_argument(
        "--symbols", type=_at_least(1), default=2, help="alphabet size (default: 2)"
    )
    abbadingo.add_argument("--seed", type=_at_least(0), default=0, help="default: 0")
    abbadingo.add_argument("--out", required=True, help="the folder to write the files in")
    abbadingo.set_defaults(run=_cmd_abbadingo)

    run = commands.add_parser(
        "run",
        parents=[reads],
        help="run an experiment config (resumable)",
        description="Run every (task, agent, run) of an experiment config that the results "
        "folder does not hold yet, then write results.csv and the report. Running it again "
        "on the same folder resumes.",
    )
    run.add_argument("config", help="a TOML config, or a shipped one: experiments/bandit")
    run.add_argument("--quick", action="store_true", help="apply the config's [quick] table")
    run.add_argument(
        "--out",
        help="the results folder (default: results/<config name>, or results/<config "
        "name>-quick with --quick)",
    )
    run.add_argument("--workers", type=_at_least(1), help="worker processes (default: all cores)")
    run.add_argument(
        "--backend",
        choices=("local", "dask"),
        default="local",
        help="local worker processes (default), or a Dask cluster",
    )
    run.add_argument("--scheduler", help="dask: a scheduler address (default: a local cluster)")
    run.add_argument(
        "--runs",
        type=_at_least(1),
        metavar="N",
        help="run only the first N runs of each (task, agent) now; a later call without "
        "--runs on the same folder runs the rest",
    )
    run.add_argument("--no-report", action="store_true", help="skip the plots and tables")
    run.add_argument(
        "--check",
        action="store_true",
        help="check the config (keys, values, specs against the environment, every agent's "
        "options) and say what would run; run nothing",
    )
    run.set_defaults(run=_cmd_run)

    report = commands.add_parser(
        "report",
        parents=[reads],
        help="plot and tabulate a results folder",
        description="Draw the learning curves (the paper's figures, and IQM curves), write "
        "the steps-to-95% table and a Markdown and HTML page into RESULTS/report.",
    )
    report.add_argument("results", help="a folder written by 'nmrl run'")
    report.set_defaults(run=_cmd_report)

    specs = commands.add_parser("specs", help="list the shipped specs")
    specs.set_defaults(run=_cmd_specs)
    return parser


#: The --syntax option of the commands that read specs.
_SYNTAX: dict[str, Any] = {
    "choices": ("nmrl", "spot", "ltlf2dfa", "lydia"),
    "default": "nmrl",
    "help": "the syntax of the specs' LTLf bodies: nmrl (default); spot, read as Spot "
    "reads a formula (its X is nmrl's weak WX, its X[!] nmrl's X); ltlf2dfa or lydia, "
    "as those tools read one (with ltlf2dfa the PPLTL bodies too; the rest stay nmrl's)",
}
_MAX_STATES_HELP = (
    "fail if compiling builds an automaton of more states than this "
    f"(default: {DEFAULT_MAX_STATES:,})"
)


def _show_warning(
    message: Warning | str,
    category: type[Warning],
    filename: str,
    lineno: int,
    file: TextIO | None = None,
    line: str | None = None,
) -> None:
    """nmrl's warnings as one message each on standard error, spec warnings located."""
    text = str(message)
    if not isinstance(message, SpecWarning):
        text = f"nmrl: warning: {text}"
    sys.stderr.write(text + "\n")


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``nmrl`` command; returns the exit status (2 on bad input)."""
    parser = _parser()
    args = parser.parse_args(argv)
    try:
        with input_limit(getattr(args, "max_input_size", None)), warnings.catch_warnings():
            warnings.showwarning = _show_warning
            status: int = args.run(args, sys.stdout)
    except NmrlError as exc:
        message = str(exc) if isinstance(exc, SpecError) else f"nmrl: error: {exc}"
        sys.stderr.write(message + "\n")
        return 2
    except BrokenPipeError:
        return 0
    except KeyboardInterrupt:
        sys.stderr.write("nmrl: interrupted\n")
        return 130
    return status


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
