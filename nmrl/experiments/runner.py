"""The sweep runner: every (task, agent, run) of a config, in parallel, resumable.

A run is a pure function of its :class:`RunPlan` (the seeds are in it), so
the same plan gives the same rows on any back end, in any order. Each
finished run is written to its own file by an atomic rename, after its
learned automata; a file that exists is a run that is done. Running a sweep
again on the same folder therefore skips what is done and redoes only what
was lost (Ctrl-C, ``kill -9``, a lost worker).

The folder::

    config.json                              the resolved config, nmrl's version, the seeds
    runs/<task>/<agent>/run-<i>.json         one finished run: its curve and automata
    automata/<task>/<agent>/run-<i>/<reward>.json, .dot
    results.csv                              tidy rows of every finished run

Back ends: ``"local"`` (worker processes from :mod:`concurrent.futures`; one
worker runs in this process) and ``"dask"`` (a ``dask.distributed`` cluster:
a scheduler's address, or a local cluster of ``workers`` processes).
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import signal
import threading
import time
import traceback
import warnings
from collections import OrderedDict
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Literal, Protocol

from nmrl._files import parse_json, read_input, write_atomically
from nmrl.errors import ConfigError, FormatError, NmrlError
from nmrl.experiments.config import PROTOCOL_KEYS, ExperimentConfig, _plain, _with_gamma
from nmrl.experiments.results import write_results

__all__ = ["Progress", "RunPlan", "SweepSummary", "plans", "run_one", "run_sweep"]

log = logging.getLogger(__name__)

Backend = Literal["local", "dask"]


@dataclass(frozen=True)
class RunPlan:
    """Everything one run needs; picklable, and enough to redo it bit for bit."""

    task: str
    spec_text: str | tuple[str, ...]  # a tuple: one per task of a multi-task world
    env: str
    agent: str
    run: int
    agent_seed: int
    eval_seed: int
    steps: int
    eval_every: int
    eval_episodes: int
    gamma: float | None = None
    training_window: int = 0
    env_options: dict[str, Any] = field(default_factory=dict)
    options: dict[str, Any] = field(default_factory=dict)

    @property
    def name(self) -> str:
        """``task/agent/run-i``: where the run's files go."""
        return f"{self.task}/{self.agent}/run-{self.run}"


def plans(config: ExperimentConfig) -> list[RunPlan]:
    """The sweep's runs, task by task, agent by agent, run by run.

    Examples
    --------
    >>> from nmrl.experiments import load_config
    >>> grid = plans(load_config("experiments/bandit", quick=True))
    >>> len(grid), grid[0].name
    (200, 'reward1/qlearning/run-0')
    """
    seeds = config.seeds
    return [
        RunPlan(
            task=task.name,
            spec_text=task.text,
            env=config.env,
            agent=agent,
            run=run,
            agent_seed=seeds[run][0],
            eval_seed=seeds[run][1],
            steps=config.steps,
            eval_every=config.eval_every,
            eval_episodes=config.eval_episodes,
            gamma=config.gamma,
            training_window=config.training_window,
            env_options=config.env_for(task),
            options=config.options_for(agent),
        )
        for task in config.tasks
        for agent in config.agents
        for run in range(config.runs)
    ]


#: The exploration rate of the optimal policy whose reward per step normalises
#: the training episodes' (the reward-machine benchmarks' protocol).
TRAINING_EPSILON = 0.1


def _training(agent: Any, window: int, per_step: Sequence[float]) -> float:
    """The mean over the last ``window`` finished episodes of each one's reward per
    step over its task's ``per_step`` (episode ``e`` is task ``e % len(per_step)``)."""
    import numpy as np

    if not window or min(per_step, default=0.0) <= 0:
        return float("nan")
    rewards, lengths = agent.episode_rewards, agent.episode_lengths
    first = max(len(lengths) - window, 0)
    if first == len(lengths):
        return 0.0
    ratios = rewards[first:] / lengths[first:]
    if len(per_step) == 1:  # one division of the mean: the single-task rows stay bit for bit
        return float(ratios.mean() / per_step[0])
    tasks = np.arange(first, len(lengths)) % len(per_step)
    return float((ratios / np.asarray(per_step, dtype=np.float64)[tasks]).mean())


def _per_step_of_tasks(evaluator: Any) -> list[float]:
    """The optimal reward per step at ε = :data:`TRAINING_EPSILON` of each task (one,
    unless the world cycles through several)."""
    tasks = evaluator.model.cycle.size
    return [
        evaluator.optimal_reward_per_step(TRAINING_EPSILON, task=task).per_episode
        for task in (range(tasks) if tasks else [None])
    ]


#: The evaluators this process made lately, by task: the runs of one task (on
#: one layout) share its optimum, random play's value and the normaliser.
_EVALUATORS: OrderedDict[tuple[Any, ...], Any] = OrderedDict()
_KEEP_EVALUATORS = 4


def _evaluator(env: Any, plan: RunPlan) -> Any:
    """The task's :class:`~nmrl.solve.Evaluator`: made once per model, spec and discount."""
    from nmrl.envs.contract import horizon_of
    from nmrl.solve import Evaluator

    model = env.unwrapped.tabular_model()
    digest = hashlib.sha256()
    for array in (model.successors, model.probabilities, model.rewards, model.labels,
                  model.terminal, model.initial):  # fmt: skip
        digest.update(array.tobytes())
    labels = (model.alphabet.kind, model.alphabet.names)
    key = (digest.hexdigest(), labels, plan.spec_text, horizon_of(env), plan.gamma)
    if key in _EVALUATORS:
        _EVALUATORS.move_to_end(key)
        return _EVALUATORS[key]
    evaluator = Evaluator(env, gamma=plan.gamma)
    _EVALUATORS[key] = evaluator
    if len(_EVALUATORS) > _KEEP_EVALUATORS:
        _EVALUATORS.popitem(last=False)
    return evaluator


def run_one(plan: RunPlan) -> dict[str, Any]:
    """Learn for ``plan.steps`` steps, evaluating the greedy policy every ``eval_every``.

    At each checkpoint the greedy policy is evaluated twice: by the discounted
    return averaged over ``eval_episodes`` sampled episodes (the paper's
    measure) and exactly (:class:`nmrl.solve.Evaluator`). With a
    ``training_window``, the checkpoint also records the reward-machine
    benchmarks' measure: the mean reward per step of the last that many
    training episodes (each episode's reward over its length), over the
    optimal policy's played with ε = 0.1 (``training``; in a multi-task world,
    each episode over its own task's optimum). Checkpoints are at
    multiples of ``eval_every`` (and at ``steps``); agents that learn whole
    episodes may overshoot one by less than an episode (``agent_steps``).

    Returns
    -------
    dict
        ``plan`` (as a dict), ``rows`` (one per checkpoint, the columns of
        :data:`~nmrl.experiments.results.COLUMNS`), ``automata`` (reward name
        to DFA JSON) and ``seconds``.
    """
    import gymnasium as gym
    import numpy as np

    from nmrl.agents import make

    start = time.perf_counter()
    with warnings.catch_warnings():
        # gymnasium's checker warns about the wrapped env on every make.
        warnings.simplefilter("ignore", UserWarning)
        env = gym.make(plan.env, reward_spec=plan.spec_text, **plan.env_options)
    window = plan.training_window
    options = {**plan.options, "record_episodes": True} if window else plan.options
    agent = make(plan.agent, env, seed=plan.agent_seed, **_with_gamma(options, plan.gamma))
    evaluator = _evaluator(env, plan)  # after make(): its reset fixes the layout
    per_step = _per_step_of_tasks(evaluator) if window else []
    rng = np.random.default_rng(plan.eval_seed)
    scaled = evaluator.optimal > evaluator.random  # else random play is optimal: no scale
    rows: list[dict[str, Any]] = []
    checkpoint = 0
    while checkpoint < plan.steps:
        checkpoint = min(checkpoint + plan.eval_every, plan.steps)
        agent.learn(max(checkpoint - agent.steps, 0))
        policy = agent.greedy_policy()
        evaluation = evaluator.evaluate(policy)
        value = evaluation.value
        membership, equivalence = agent.source.queries()
        rows.append(
            {
                "task": plan.task,
                "agent": plan.agent,
                "run": plan.run,
                "seed": plan.agent_seed,
                "step": checkpoint,
                "agent_steps": agent.steps,
                "eval_return": float(evaluator.returns(policy, plan.eval_episodes, seed=rng).mean())
                if plan.eval_episodes
                else float("nan"),
                "value": value,
                "normalised": evaluator.rescale(value) if scaled else float("nan"),
                "optimal": evaluator.optimal,
                "regret": evaluator.regret(value),
                "payments": float(evaluation.payments.sum()),
                "optimal_payments": float(evaluator.optimal_payments.sum()),
                "automaton_states": sum(d.n_states for d in policy.automata),
                "training": _training(agent, window, per_step),
                "membership_queries": membership,
                "equivalence_queries": equivalence,
                "wall_time": time.perf_counter() - start,
            }
        )
    learned = agent.source.learns
    automata = dict(zip(agent.rewards, agent.automata, strict=True)) if learned else {}
    return {
        "plan": asdict(plan),
        "rows": rows,
        "automata": {name: dfa.to_json() for name, dfa in automata.items()},
        "seconds": time.perf_counter() - start,
    }


class Progress(Protocol):
    """What the runner reports to (the CLI's progress bar or log lines)."""

    def start(self, total: int, done: int) -> None:
        """``total`` runs in the sweep, ``done`` of them already on disk."""

    def finished(self, result: dict[str, Any]) -> None:
        """A run finished and was written."""


@dataclass
class SweepSummary:
    """What a call of :func:`run_sweep` did."""

    out: Path
    total: int
    skipped: int  # already done
    ran: int
    seconds: float
    failed: list[tuple[str, str]] = field(default_factory=list)  # (run, error); see failed/


def _check_folder(out: Path, config: ExperimentConfig) -> None:
    """Refuse a folder that holds runs of another protocol; otherwise save the config."""
    path = out / "config.json"
    write_atomically(path, json.dumps(folder_config(out, config), indent=2) + "\n")


def folder_config(out: str | Path, config: ExperimentConfig) -> dict[str, Any]:
    """The ``config.json`` a sweep of ``config`` in the folder ``out`` would write; nothing written.

    Besides the resolved config, ``config.json`` keeps, under ``"held"``, every
    task's spec text and every agent's options that the folder ever ran with,
    so that a config that drops an agent and later brings it back with other
    options is refused too.

    Raises
    ------
    ConfigError
        If the folder holds runs of another protocol, or a ``config.json``
        that nmrl did not write.
    """
    from nmrl import __version__

    out = Path(out)
    path = out / "config.json"
    document = {"nmrl_version": __version__, **config.to_json()}
    held: dict[str, dict[str, Any]] = {
        "tasks": {t.name: _plain(t.text) for t in config.tasks},
        "agent_options": {a: config.options_for(a) for a in config.agents},
    }
    if path.exists():
        try:
            old = parse_json(read_input(path, what="config"), where=str(path))
        except FormatError as err:
            raise ConfigError(f"unreadable: {err.message}", filename=err.where) from None
        # Folders written before "held" existed have none.
        empty: dict[str, Any] = {"tasks": {}, "agent_options": {}}
        before = old.get("held", empty) if isinstance(old, dict) else None
        if not (
            isinstance(before, dict)
            and isinstance(before.get("tasks"), dict)
            and isinstance(before.get("agent_options"), dict)
        ):
            raise ConfigError(
                "not a config that 'nmrl run' wrote: choose another --out", filename=str(path)
            )
        for key in PROTOCOL_KEYS:
            if old.get(key) != document[key]:
                raise _other_protocol(out, config, key, f"{key!r} was {old.get(key)!r}")
        for task, text in held["tasks"].items():
            if before["tasks"].get(task, text) != text:
                raise _other_protocol(out, config, f"tasks.{task}", "task had another spec")
        for agent, options in held["agent_options"].items():
            if before["agent_options"].get(agent, options) != options:
                raise _other_protocol(
                    out, config, "options",
                    f"agent {agent!r} had the options {before['agent_options'][agent]!r}, "
                    f"not {options!r}",
                )  # fmt: skip
        held = {k: {**before[k], **held[k]} for k in held}
    return {**document, "held": held}


def _other_protocol(out: Path, config: ExperimentConfig, key: str, what: str) -> ConfigError:
    return ConfigError(
        f"the folder {out} holds runs whose {what}; choose another --out (or delete the folder)",
        filename=config.source,
        key=key,
    )


def _done(out: Path, plan: RunPlan) -> bool:
    path = out / "runs" / f"{plan.name}.json"
    if not path.exists():
        return False
    try:
        json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        log.warning("%s is unreadable: the run is done again", path)
        return False
    return True


def _save(out: Path, result: dict[str, Any]) -> None:
    """The automata first, then the run file: a run file means all of it is there."""
    from nmrl.automata import DFA

    plan = RunPlan(**result["plan"])
    folder = out / "automata" / plan.name
    for reward, document in result["automata"].items():
        dfa = DFA.from_json(document)
        write_atomically(folder / f"{reward}.json", json.dumps(document, indent=2) + "\n")
        write_atomically(folder / f"{reward}.dot", dfa.to_dot(name=reward))
    write_atomically(out / "runs" / f"{plan.name}.json", json.dumps(result) + "\n")


def _interrupted(err: BaseException) -> bool:
    """Whether ``err`` comes of Ctrl-C or SIGTERM: a handler that raises while
    compiled code hands back its result shows as a SystemError whose cause
    is the KeyboardInterrupt."""
    seen: BaseException | None = err
    while seen is not None:
        if isinstance(seen, KeyboardInterrupt):
            return True
        seen = seen.__cause__ or seen.__context__
    return False


def _attempt(plan: RunPlan) -> dict[str, Any]:
    """:func:`run_one`, with an exception turned into a result that says what
    went wrong; an interrupt stays one (the sweep stops, the run is not
    marked failed)."""
    try:
        return run_one(plan)
    except Exception as err:
        if _interrupted(err):
            raise KeyboardInterrupt from None
        return {
            "plan": asdict(plan),
            "error": f"{type(err).__name__}: {err}",
            "traceback": traceback.format_exc(),
        }


def _ignore_interrupts() -> None:
    # Ctrl-C is the calling process's to handle: it stops the workers itself,
    # with SIGTERM, which must end a worker whatever handler the caller set.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _stop(pool: ProcessPoolExecutor) -> None:
    """Stop the workers now: an interrupted sweep must not wait for their runs."""
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        process.terminate()
    for process in processes:
        process.join(timeout=10)


_INTERRUPTS = (signal.SIGINT, signal.SIGTERM)
_POLL = 0.2  # seconds between looks at held-back signals while waiting for runs


class _HeldSignals:
    """Hold back Ctrl-C and SIGTERM while the pool is driven; run their handlers at safe points.

    A handler that raises (Python's ``KeyboardInterrupt`` on Ctrl-C, the CLI's
    on SIGTERM) may fire inside :func:`concurrent.futures.wait` while it holds
    the futures' locks. The pool's manager thread then waits for those locks
    forever, and so does the interpreter at exit, which joins that thread.
    Here a signal is only noted; :meth:`deliver` calls the handler that was
    set, where no lock is held. Only Python-level handlers are held back, and
    only in the main thread (the only one that receives them).
    """

    def __init__(self) -> None:
        self.previous: dict[int, Callable[[int, Any], Any]] = {}
        self.pending: list[int] = []

    def __enter__(self) -> _HeldSignals:
        if threading.current_thread() is threading.main_thread():
            for signum in _INTERRUPTS:
                handler = signal.getsignal(signum)
                if callable(handler):
                    self.previous[signum] = handler
                    signal.signal(signum, self._note)
        return self

    def _note(self, signum: int, frame: object) -> None:
        self.pending.append(signum)

    def deliver(self) -> None:
        """Run the handlers of the signals noted so far (they may raise)."""
        while self.pending:
            signum = self.pending.pop(0)
            self.previous[signum](signum, None)

    def __exit__(self, kind: type[BaseException] | None, *rest: object) -> None:
        for signum, handler in self.previous.items():
            signal.signal(signum, handler)
        if kind is None:
            self.deliver()


def _local(plans: list[RunPlan], workers: int) -> Iterator[dict[str, Any]]:
    if workers <= 1:
        for plan in plans:
            yield _attempt(plan)
        return
    with _HeldSignals() as signals:
        yield from _pooled(plans, workers, signals)


def _pooled(plans: list[RunPlan], workers: int, signals: _HeldSignals) -> Iterator[dict[str, Any]]:
    pending = list(plans)
    stalled = 0  # pools lost in a row without a finished run
    while pending:
        pool = ProcessPoolExecutor(workers, initializer=_ignore_interrupts)
        futures: dict[Future[dict[str, Any]], RunPlan] = {
            pool.submit(_attempt, p): p for p in pending
        }
        try:
            while futures:
                finished, _ = wait(futures, timeout=_POLL, return_when=FIRST_COMPLETED)
                signals.deliver()
                for future in finished:
                    plan = futures.pop(future)
                    result = future.result()
                    pending.remove(plan)
                    stalled = 0
                    yield result
                    signals.deliver()
        except BrokenProcessPool:
            # A worker died (killed, out of memory): a new pool for what is left.
            pool.shutdown(wait=False, cancel_futures=True)
            stalled += 1
            if stalled > 3:
                raise NmrlError(
                    "worker processes died 4 times in a row with no run finished; giving up"
                ) from None
            log.warning("a worker process died; running %d runs again", len(pending))
        except BaseException:
            _stop(pool)
            raise
        else:
            pool.shutdown(wait=True)


#: Seconds to wait for a Dask scheduler to answer.
_CONNECT_TIMEOUT = 10


def _dask(plans: list[RunPlan], workers: int, scheduler: str | None) -> Iterator[dict[str, Any]]:
    try:
        import dask.distributed
    except ImportError:
        raise NmrlError(
            "the dask back end needs dask.distributed: pip install 'nmrl[dask]'"
        ) from None
    distributed: Any = dask.distributed  # untyped
    if scheduler is None:
        cluster = distributed.LocalCluster(
            n_workers=max(workers, 1), threads_per_worker=1, processes=True, dashboard_address=None
        )
        client = distributed.Client(cluster)
    else:
        cluster = None
        try:
            client = distributed.Client(scheduler, timeout=_CONNECT_TIMEOUT)
        except (OSError, ValueError, TypeError) as err:
            raise NmrlError(f"cannot reach the Dask scheduler {scheduler!r}: {err}") from None
    try:
        # retries: a run on a lost worker is run again elsewhere.
        futures = client.map(_attempt, plans, pure=False, retries=2)
        for future in distributed.as_completed(futures):
            yield future.result()
            future.release()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def run_sweep(
    config: ExperimentConfig,
    out: str | Path,
    *,
    backend: Backend = "local",
    workers: int | None = None,
    scheduler: str | None = None,
    progress: Progress | None = None,
    only: Callable[[RunPlan], bool] | None = None,
) -> SweepSummary:
    """Run every run of ``config`` that ``out`` does not hold yet, and tabulate them all.

    Parameters
    ----------
    config : ExperimentConfig
    out : str or Path
        The results folder (created if need be). A folder that holds a sweep
        with another protocol (steps, seeds, options...) is refused.
    backend : {"local", "dask"}
    workers : int, optional
        Worker processes (default: the number of cores).
    scheduler : str, optional
        For ``"dask"``: a scheduler's address; by default a local cluster.
    progress : Progress, optional
        Told of the start and of each finished run.
    only : callable, optional
        Run only the plans for which it is true (the others are left for later).

    Returns
    -------
    SweepSummary

    Raises
    ------
    ConfigError
        If ``out`` holds a sweep with another protocol.
    """
    if backend not in ("local", "dask"):
        raise NmrlError(f"backend must be 'local' or 'dask', not {backend!r}")
    if scheduler is not None and backend != "dask":
        raise NmrlError("a scheduler address needs the dask back end")
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise FormatError("the results folder is a file, not a folder", where=str(out))
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise FormatError(
            f"cannot make the results folder: {err.strerror}", where=str(out)
        ) from None
    _check_folder(out, config)
    grid = plans(config)
    done = {p.name for p in grid if _done(out, p)}
    todo = [p for p in grid if p.name not in done and (only is None or only(p))]
    n_workers = workers if workers is not None else (os.cpu_count() or 1)
    if progress is not None:
        progress.start(len(grid), len(done))
    start = time.perf_counter()
    ran = 0
    results: Iterable[dict[str, Any]] = (
        _local(todo, n_workers) if backend == "local" else _dask(todo, n_workers, scheduler)
    )
    failed: list[tuple[str, str]] = []
    try:
        for result in results:
            name = RunPlan(**result["plan"]).name
            if "error" in result:
                write_atomically(out / "failed" / f"{name}.txt", result["traceback"])
                failed.append((name, result["error"]))
                continue
            _save(out, result)
            (out / "failed" / f"{name}.txt").unlink(missing_ok=True)
            ran += 1
            if progress is not None:
                progress.finished(result)
    finally:
        write_results(out, grid)
    return SweepSummary(
        out=out,
        total=len(grid),
        skipped=len(done),
        ran=ran,
        seconds=time.perf_counter() - start,
        failed=failed,
    )
