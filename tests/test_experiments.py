import csv
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from nmrl.cli import main
from nmrl.envs import ACTIONS
from nmrl.errors import ConfigError
from nmrl.experiments import (
    COLUMNS,
    interquartile_mean,
    iqm_interval,
    iqm_intervals,
    load_config,
    parse_config,
    plans,
    read_results,
    run_one,
    run_sweep,
    steps_to,
)
from nmrl.experiments.report import steps_table
from nmrl.solve import Evaluator, GreedyPolicy
from nmrl.spec import load_spec

_real_run_one = run_one

TINY = """\
name = "tiny"
env = "nmrl/NonMarkovianBandit-v0"
agents = ["qlearning", "rmax+oracle", "qlearning+lstar", "rmax+edsm"]
runs = 2
root_seed = 7
steps = 20000
eval_every = 10000
eval_episodes = 5

[tasks]
r1 = "bandit/reward1"
r3 = "bandit/reward3"

[options]
epsilon_decay = 1e-4

[options.qlearning]
initial_value = 5.0

[options.rmax]
replan_interval = 500

[quick]
steps = 2000
eval_every = 1000
"""


@pytest.fixture
def tiny(tmp_path):
    path = tmp_path / "tiny.toml"
    path.write_text(TINY)
    return path


def rows_without_time(path):
    with open(path) as handle:
        return [
            {k: v for k, v in row.items() if k != "wall_time"} for row in csv.DictReader(handle)
        ]


# --- configs -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    "name", ["experiments/bandit", "experiments/robot_world", "experiments/robot_world_paper"]
)
@pytest.mark.parametrize("quick", [False, True])
def test_shipped_configs_load(name, quick):
    config = load_config(name, quick=quick)
    # the paper's four rewards (the bandit's reward 4 also with both automata mattering)
    assert len(config.tasks) == (5 if name == "experiments/bandit" else 4)
    assert len(config.agents) == 8
    assert (config.runs == 11) != quick
    seeds = config.seeds
    assert len(set(seeds)) == config.runs  # distinct per run
    assert seeds == load_config(name, quick=quick).seeds  # and derived, not drawn


def test_the_shipped_configs_follow_the_paper():
    bandit = load_config("experiments/bandit")
    assert (bandit.steps, bandit.eval_every, bandit.eval_episodes, bandit.gamma) == (
        4_000_000, 100_000, 20, 0.99)  # fmt: skip
    world = load_config("experiments/robot_world")
    assert (world.steps, world.eval_every, world.eval_episodes, world.gamma, world.runs) == (
        25_000_000, 1_000_000, 20, 0.999999, 11)  # fmt: skip
    # The paper's setting differs only in its labels: the same runs, layouts and optimum.
    paper = load_config("experiments/robot_world_paper")
    assert paper.env_options == {"labelling": "paper"}
    assert (paper.steps, paper.eval_every, paper.runs, paper.seeds, paper.agents) == (
        world.steps, world.eval_every, world.runs, world.seeds, world.agents)  # fmt: skip
    assert [t.text for t in paper.tasks] == [t.text for t in world.tasks]
    assert paper.options_for("rmax+edsm") == world.options_for("rmax+edsm")
    growth = {"relearn_growth": 0.5}  # the L* agents' passive model over 6,301 labels
    assert paper.options_for("rmax+lstar") == {**world.options_for("rmax+lstar"), **growth}


def test_options_merge_from_common_to_agent(tiny):
    config = load_config(tiny)
    assert config.options_for("qlearning+lstar") == {"epsilon_decay": 1e-4, "initial_value": 5.0}
    assert config.options_for("rmax+edsm") == {"epsilon_decay": 1e-4, "replan_interval": 500}
    quick = load_config(tiny, quick=True)
    assert (quick.steps, quick.eval_every, quick.runs) == (2000, 1000, 2)


@pytest.mark.parametrize(
    ("change", "key", "words"),
    [
        (("steps = 20000", "stepz = 6000"), "stepz", "did you mean 'steps'"),
        (("steps = 20000", "steps = -5"), "steps", "positive integer"),
        (("steps = 20000", 'steps = "many"'), "steps", "positive integer"),
        (("eval_every = 10000", "eval_every = 90000"), "eval_every", "more than steps"),
        (("runs = 2", "runs = 0"), "runs", "positive integer"),
        (('"rmax+edsm"]', '"rmax+edsn"]'), "agents[3]", "did you mean 'rmax+edsm'"),
        (('r1 = "bandit/reward1"', 'r1 = "bandit/reward9"'), "tasks.r1", "cannot load the spec"),
        (("[options.qlearning]", "[options.qlearnin]"), "options.qlearnin", "RL algorithm"),
        (
            ("initial_value = 5.0", "initial_valu = 5.0"),
            "options.qlearning.initial_valu",
            "did you mean 'initial_value'",
        ),
        (
            ("initial_value = 5.0", 'initial_value = "high"'),
            "options.qlearning.initial_value",
            "must be a number, not 'high'",
        ),
        (("initial_value = 5.0", "alpha = -1.0"), "options.qlearning.alpha", "(0, 1]"),
        (("runs = 2", "runs = 2\ngamma = 1.5"), "gamma", "(0, 1]"),
        (
            ('env = "nmrl/NonMarkovianBandit-v0"', 'env = "nmrl/Nothing-v0"'),
            "env",
            "no gymnasium environment",
        ),
        (("[quick]\nsteps = 2000", "[quick]\nstepz = 2000"), "quick.stepz", "unknown key"),
        (('agents = ["qlearning", ', "agents = [qlearning, "), "", "not valid TOML"),
        (("eval_every = 10000\n", ""), "eval_every", "missing"),
        (('r3 = "bandit/reward3"', '"../r3" = "bandit/reward3"'), "tasks.../r3", "task name"),
    ],
)
def test_malformed_configs_name_the_key(change, key, words):
    text = TINY.replace(*change)
    assert text != TINY
    with pytest.raises(ConfigError) as info:
        parse_config(text, filename="tiny.toml")
    assert info.value.filename == "tiny.toml"
    assert info.value.key == key
    assert words in str(info.value)
    assert str(info.value).startswith(f"tiny.toml: {key}: " if key else "tiny.toml: ")


def test_a_bad_spec_of_a_task_shows_where_it_is_wrong(tmp_path):
    (tmp_path / "bad.nmr").write_text(
        "alphabet events { a1 a2 a3 a4 }\nreward r = 1 regex { a5 }\n"
    )
    (tmp_path / "c.toml").write_text(TINY.replace('"bandit/reward1"', '"bad.nmr"'))
    with pytest.raises(ConfigError) as info:
        load_config(tmp_path / "c.toml")
    assert info.value.key == "tasks.r1"
    assert ":2:" in str(info.value) and "a5" in str(info.value)  # the spec's line


def test_cli_reports_a_malformed_config_with_status_2(tmp_path, capsys):
    path = tmp_path / "c.toml"
    path.write_text(TINY.replace("runs = 2", "runs = -1"))
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert f"{path}: runs: must be a positive integer, not -1" in err
    assert "Traceback" not in err
    assert not (tmp_path / "out").exists()
    assert main(["run", str(tmp_path / "missing.toml")]) == 2
    assert "no such config file" in capsys.readouterr().err


# --- runs and sweeps ---------------------------------------------------------------------


def test_a_run_is_a_function_of_its_plan(tiny):
    plan = next(p for p in plans(load_config(tiny)) if p.agent == "rmax+edsm")
    first, second = run_one(plan), run_one(plan)
    # As text, so that NaN columns (no training window here) compare equal.
    strip = [repr({k: v for k, v in r.items() if k != "wall_time"}) for r in first["rows"]]
    assert strip == [repr({k: v for k, v in r.items() if k != "wall_time"}) for r in second["rows"]]
    assert first["automata"] == second["automata"]
    assert [r["step"] for r in first["rows"]] == [10000, 20000]
    assert all(r["agent_steps"] >= r["step"] for r in first["rows"])


def test_tiny_sweep_end_to_end_through_the_cli(tiny, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", str(tiny), "--out", str(out), "--workers", "2"]) == 0
    stdout = capsys.readouterr().out
    assert "16 runs done" in stdout and "report.md" in stdout
    rows = read_results(out)
    assert len(rows) == 2 * 4 * 2 * 2  # tasks x agents x runs x checkpoints
    assert set(rows[0]) == set(COLUMNS)
    config = json.loads((out / "config.json").read_text())
    assert config["nmrl_version"] and len(config["seeds"]) == 2
    assert config["tasks"]["r1"]["text"].startswith("# Bandit, reward 1")
    # The exact value, its normalised form and the sampled return agree in kind.
    for row in rows:
        assert row["value"] <= row["optimal"] + 1e-9
        assert row["normalised"] <= 1 + 1e-9
        assert row["regret"] == pytest.approx((row["optimal"] - row["value"]) / 1.0)  # reward 1
        assert row["payments"] >= 0.0 and row["optimal_payments"] > 0.0
    oracle = [r for r in rows if r["agent"] == "rmax+oracle" and r["step"] == 20000]
    assert all(r["normalised"] == pytest.approx(1.0) for r in oracle)
    assert all(r["payments"] == pytest.approx(r["optimal_payments"]) for r in oracle)
    paid = (out / "report" / "steps_to_paid.md").read_text()
    assert "final payments / optimum's" in paid and "| r1 | rmax+oracle |" in paid
    assert "within 5% of the optimum's" in (out / "report" / "report.md").read_text()
    # A results file written before the payment columns reads, with NaN there.
    old = out / "old.csv"
    lines = (out / "results.csv").read_text().splitlines()
    header = lines[0].split(",")
    keep = [i for i, c in enumerate(header) if c not in ("regret", "payments", "optimal_payments")]
    old.write_text("\n".join(",".join(line.split(",")[i] for i in keep) for line in lines) + "\n")
    before = read_results(old)
    assert [r["value"] for r in before] == [r["value"] for r in rows]
    assert all(math.isnan(r["payments"]) for r in before)
    assert all(r["automaton_states"] == 6 for r in oracle if r["task"] == "r1")
    lstar = [r for r in rows if r["agent"] == "qlearning+lstar"]
    assert max(r["equivalence_queries"] for r in lstar) >= 1
    # Learned automata, as JSON and DOT, for the learning agents only.
    learned = out / "automata" / "r3" / "qlearning+lstar" / "run-0"
    document = json.loads((learned / "three_three_two.json").read_text())
    assert document["states"] >= 1
    assert (learned / "three_three_two.dot").read_text().startswith("digraph")
    assert not (out / "automata" / "r3" / "rmax+oracle").exists()
    report = out / "report"
    for name in ("returns.png", "normalised.png", "steps_to_95.md", "report.md", "report.html"):
        assert (report / name).stat().st_size > 0
    assert (report / "returns.png").read_bytes()[:4] == b"\x89PNG"
    assert "| r1 | rmax+oracle |" in (report / "steps_to_95.md").read_text()
    # Run again on the same folder: nothing to do.
    assert main(["run", str(tiny), "--out", str(out), "--no-report"]) == 0
    assert "0 runs done" in capsys.readouterr().out


def test_a_resumed_sweep_equals_an_uninterrupted_one(tiny, tmp_path):
    config = load_config(tiny)
    run_sweep(config, tmp_path / "whole", workers=1)
    # The first half, then the rest: what is on disk is not redone.
    half = run_sweep(config, tmp_path / "parts", workers=1, only=lambda p: p.run == 0)
    assert (half.ran, half.skipped) == (8, 0)
    before = (tmp_path / "parts" / "runs" / "r1" / "rmax+edsm" / "run-0.json").stat().st_mtime_ns
    rest = run_sweep(config, tmp_path / "parts", workers=2)
    assert (rest.ran, rest.skipped) == (8, 8)
    after = (tmp_path / "parts" / "runs" / "r1" / "rmax+edsm" / "run-0.json").stat().st_mtime_ns
    assert before == after
    assert rows_without_time(tmp_path / "whole" / "results.csv") == rows_without_time(
        tmp_path / "parts" / "results.csv"
    )


def test_cli_runs_the_first_runs_now_and_the_rest_later(tiny, tmp_path, capsys):
    out = str(tmp_path / "out")
    assert main(["run", str(tiny), "--out", out, "--runs", "1", "--no-report"]) == 0
    assert "8 runs done" in capsys.readouterr().out
    assert {r["run"] for r in read_results(out)} == {0}
    assert main(["run", str(tiny), "--out", out, "--no-report"]) == 0
    captured = capsys.readouterr()
    assert "8 runs done" in captured.out and "8 already done" in captured.err
    assert {r["run"] for r in read_results(out)} == {0, 1}
    with pytest.raises(SystemExit) as exit_:  # argparse's error
        main(["run", str(tiny), "--out", out, "--runs", "0"])
    assert exit_.value.code == 2


def test_kill_9_midway_then_resume(tiny, tmp_path):
    text = TINY.replace("runs = 2", "runs = 6").replace("steps = 20000", "steps = 40000")
    tiny.write_text(text)
    out = tmp_path / "killed"
    command = [sys.executable, "-m", "nmrl.cli", "run", str(tiny), "--out", str(out),
               "--workers", "1", "--no-report"]  # fmt: skip
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    runs = out / "runs"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and len(list(runs.glob("*/*/*.json"))) < 3:
        time.sleep(0.01)
    os.kill(process.pid, signal.SIGKILL)
    process.wait()
    finished = len(list(runs.glob("*/*/*.json")))
    assert 3 <= finished < 48, "the sweep was not killed midway"
    resumed = subprocess.run(command, capture_output=True, text=True)
    assert resumed.returncode == 0, resumed.stderr
    assert f"{finished} already done" in resumed.stderr
    assert not list(out.rglob(".nmrl-*.tmp"))  # no half-written file was kept
    whole = tmp_path / "whole"
    run_sweep(load_config(tiny), whole, workers=2)
    assert rows_without_time(out / "results.csv") == rows_without_time(whole / "results.csv")


def _dies_once(plan):
    """run_one, except that the first run of each agent kills its worker process."""
    marker = Path(os.environ["NMRL_TEST_MARKERS"]) / f"{plan.task}-{plan.agent}-{plan.run}"
    if plan.run == 0 and not marker.exists():
        marker.touch()
        os._exit(1)
    return _real_run_one(plan)


def test_a_lost_worker_process_is_replaced_and_its_runs_redone(tiny, tmp_path, monkeypatch):
    import multiprocessing

    from nmrl.experiments import runner

    if multiprocessing.get_start_method() != "fork":
        pytest.skip("the patched run function reaches the workers only when they are forked")
    (tmp_path / "markers").mkdir()
    monkeypatch.setenv("NMRL_TEST_MARKERS", str(tmp_path / "markers"))
    monkeypatch.setattr(runner, "run_one", _dies_once)
    config = load_config(tiny)
    summary = run_sweep(config, tmp_path / "lost", workers=2)
    assert summary.ran == 16
    assert len(list((tmp_path / "markers").iterdir())) == 8  # every agent's run 0 died once
    monkeypatch.undo()
    run_sweep(config, tmp_path / "whole", workers=1)
    assert rows_without_time(tmp_path / "lost" / "results.csv") == rows_without_time(
        tmp_path / "whole" / "results.csv"
    )


def test_a_failing_run_is_reported_and_the_others_are_kept(tiny, tmp_path, monkeypatch, capsys):
    from nmrl.experiments import runner

    def fails_on_r3_edsm(plan):
        if (plan.task, plan.agent, plan.run) == ("r3", "rmax+edsm", 1):
            raise ValueError("boom")
        return _real_run_one(plan)

    monkeypatch.setattr(runner, "run_one", fails_on_r3_edsm)
    out = str(tmp_path / "out")
    assert main(["run", str(tiny), "--out", out, "--workers", "1"]) == 1
    err = capsys.readouterr().err
    assert "run r3/rmax+edsm/run-1 failed: ValueError: boom" in err
    assert "1 runs failed" in err and "Traceback" not in err
    assert (
        "ValueError: boom"
        in (tmp_path / "out" / "failed" / "r3" / "rmax+edsm" / "run-1.txt").read_text()
    )
    assert len({(r["task"], r["agent"], r["run"]) for r in read_results(out)}) == 15
    monkeypatch.undo()
    assert main(["run", str(tiny), "--out", out, "--workers", "1", "--no-report"]) == 0
    assert "1 runs done" in capsys.readouterr().out
    assert not (tmp_path / "out" / "failed" / "r3" / "rmax+edsm" / "run-1.txt").exists()


def test_an_interrupt_inside_compiled_code_stops_the_sweep_and_fails_no_run(
    tiny, tmp_path, monkeypatch, capsys
):
    # A SIGTERM or Ctrl-C handler that raises while a numba kernel hands back
    # its result reaches Python as a SystemError caused by the KeyboardInterrupt
    # (seen on a one-worker sweep stopped during EDSM): it was recorded as a
    # failed run, and the sweep went on to the next.
    from nmrl.experiments import runner

    def interrupted_on_r3_edsm(plan):
        if (plan.task, plan.agent, plan.run) == ("r3", "rmax+edsm", 1):
            try:
                raise KeyboardInterrupt
            except KeyboardInterrupt as err:
                raise SystemError("returned a result with an exception set") from err
        return _real_run_one(plan)

    monkeypatch.setattr(runner, "run_one", interrupted_on_r3_edsm)
    out = tmp_path / "out"
    assert main(["run", str(tiny), "--out", str(out), "--workers", "1", "--no-report"]) == 130
    assert "interrupted; the finished runs are saved" in capsys.readouterr().err
    assert not (out / "failed").exists()
    done = {(r["task"], r["agent"], r["run"]) for r in read_results(out)}
    assert ("r3", "rmax+edsm", 1) not in done and len(done) < 16


def test_sigterm_stops_a_sweep_and_keeps_what_is_done(tiny, tmp_path):
    tiny.write_text(
        TINY.replace("runs = 2", "runs = 40").replace("steps = 20000", "steps = 200000")
    )
    out = tmp_path / "out"
    command = [sys.executable, "-m", "nmrl.cli", "run", str(tiny), "--out", str(out),
               "--workers", "2", "--no-report"]  # fmt: skip
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and len(list(out.glob("runs/*/*/*.json"))) < 2:
        time.sleep(0.01)
    process.terminate()
    _, err = process.communicate(timeout=60)
    assert process.returncode == 130, err
    assert "interrupted; the finished runs are saved" in err and "Traceback" not in err, err
    done = len(list(out.glob("runs/*/*/*.json")))
    assert 2 <= done < 320
    assert len({(r["task"], r["agent"], r["run"]) for r in read_results(out)}) == done


def _raise_interrupt(signum, frame):
    raise KeyboardInterrupt


def test_held_signals_run_their_handler_only_when_delivered():
    # Raised inside concurrent.futures.wait, an interrupt can leave the futures'
    # locks held, and the pool's manager thread and the interpreter's exit wait
    # for them forever; so the sweep holds signals back and delivers them itself.
    from nmrl.experiments.runner import _HeldSignals

    previous = signal.signal(signal.SIGTERM, _raise_interrupt)
    previous_int = signal.signal(signal.SIGINT, signal.SIG_IGN)  # as in a background job
    try:
        with _HeldSignals() as held:
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(0.05)  # the handler runs in this thread, between bytecodes
            assert held.pending == [signal.SIGTERM]
            with pytest.raises(KeyboardInterrupt):
                held.deliver()
            assert held.pending == []
            held.deliver()  # nothing left to deliver
        assert signal.getsignal(signal.SIGTERM) is _raise_interrupt
        with pytest.raises(KeyboardInterrupt), _HeldSignals():
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(0.05)  # held until the block ends, then delivered
        assert signal.getsignal(signal.SIGTERM) is _raise_interrupt
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        signal.signal(signal.SIGINT, signal.default_int_handler)
        with _HeldSignals() as held:  # a default action is not a Python handler: left alone
            assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL
            assert held.previous.keys() == {signal.SIGINT}
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    finally:
        signal.signal(signal.SIGTERM, previous)
        signal.signal(signal.SIGINT, previous_int)


def test_workers_die_on_sigterm_whatever_handler_the_caller_set():
    # The CLI turns SIGTERM into an interrupt; forked workers must not inherit
    # that, or stopping them would wait for their runs to end.
    from concurrent.futures import ProcessPoolExecutor

    from nmrl.experiments import runner

    previous = signal.signal(signal.SIGTERM, lambda signum, frame: None)
    try:
        with ProcessPoolExecutor(1, initializer=runner._ignore_interrupts) as pool:
            handlers = pool.submit(_handlers).result()
    finally:
        signal.signal(signal.SIGTERM, previous)
    assert handlers == (signal.SIG_IGN, signal.SIG_DFL)


def _handlers():
    return signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)


def test_dask_local_cluster_gives_the_local_rows(tiny, tmp_path):
    pytest.importorskip("dask.distributed")
    config = load_config(tiny)
    run_sweep(config, tmp_path / "local", workers=1)
    run_sweep(config, tmp_path / "dask", backend="dask", workers=2)
    assert rows_without_time(tmp_path / "local" / "results.csv") == rows_without_time(
        tmp_path / "dask" / "results.csv"
    )


def test_dask_scheduler_address_through_the_cli(tiny, tmp_path, capsys):
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
        host="127.0.0.1",
    ) as cluster:  # fmt: skip
        argv = ["run", str(tiny), "--out", str(tmp_path / "remote"), "--no-report",
                "--backend", "dask", "--scheduler", cluster.scheduler_address]  # fmt: skip
        assert main(argv) == 0
    assert "16 runs done" in capsys.readouterr().out
    run_sweep(load_config(tiny), tmp_path / "local", workers=1)
    assert rows_without_time(tmp_path / "remote" / "results.csv") == rows_without_time(
        tmp_path / "local" / "results.csv"
    )
    assert main(["run", str(tiny), "--scheduler", "tcp://127.0.0.1:1"]) == 2
    assert "needs the dask back end" in capsys.readouterr().err


def test_a_folder_of_another_protocol_is_refused(tiny, tmp_path):
    run_sweep(load_config(tiny, quick=True), tmp_path / "out", workers=1)
    with pytest.raises(ConfigError) as info:
        run_sweep(load_config(tiny), tmp_path / "out", workers=1)
    assert info.value.key == "steps"
    assert "another --out" in str(info.value)


def test_a_sweep_may_grow_but_not_change_what_it_ran(tiny, tmp_path):
    out = tmp_path / "out"
    small = TINY.replace('"qlearning+lstar", "rmax+edsm"]', '"qlearning+lstar"]')
    run_sweep(parse_config(small, filename=str(tiny)), out, workers=1)
    # More agents and runs: only the new runs run.
    summary = run_sweep(load_config(tiny), out, workers=1)
    assert (summary.skipped, summary.ran) == (12, 4)
    # Dropping rmax+edsm, then bringing it back with other options, is refused.
    run_sweep(parse_config(small, filename=str(tiny)), out, workers=1)
    changed = TINY + '\n[options."rmax+edsm"]\nprobe_every = 0\n'
    with pytest.raises(ConfigError) as info:
        run_sweep(parse_config(changed, filename=str(tiny)), out, workers=1)
    assert info.value.key == "options" and "'rmax+edsm'" in str(info.value)
    other_spec = TINY.replace('r3 = "bandit/reward3"', 'r3 = "bandit/reward4"')
    with pytest.raises(ConfigError) as info:
        run_sweep(parse_config(other_spec, filename=str(tiny)), out, workers=1)
    assert info.value.key == "tasks.r3"


# --- evaluation and statistics -----------------------------------------------------------


def test_sampled_returns_average_to_the_exact_value():
    # A random policy with a view of its own (reward 1's DFA) on Robot World reward 4.
    env = gym.make("nmrl/RobotWorld-v0", layout_seed=2, reward_spec="robot_world/reward4")
    env.reset(seed=0)
    view = load_spec("robot_world/reward1").rewards["pick_after_cleaning"].dfa
    evaluator = Evaluator(env, gamma=0.98)
    rng = np.random.default_rng(5)
    # Random moves (which slip), but clean, pick and put where they work; the
    # moves differ by the view's state.
    world = env.unwrapped
    actions = rng.integers(4, size=(900, view.n_states))
    for s in range(900):
        for action in ("clean", "pick", "put"):
            if world._legal(world._decode(s), action):
                actions[s] = ACTIONS.index(action)
    policy = GreedyPolicy(actions.reshape(-1), (view,))
    returns = evaluator.returns(policy, 4000, seed=1)
    se = returns.std() / math.sqrt(returns.size)
    assert se > 0.05
    assert abs(returns.mean() - evaluator.value(policy)) < 4 * se
    assert np.array_equal(returns[:10], evaluator.returns(policy, 10, seed=1))


def test_sampled_returns_of_the_optimal_bandit_policy_are_the_optimum():
    env = gym.make("nmrl/NonMarkovianBandit-v0", reward_spec="bandit/reward3")
    evaluator = Evaluator(env)
    spec = load_spec("bandit/reward3")
    dfa = spec.rewards["three_three_two"].dfa
    # a3 a3 a2 forever, driven by the reward's own DFA: deterministic.
    word = [2, 2, 1]
    actions = np.zeros(dfa.n_states, dtype=np.int64)
    q = dfa.initial
    for t in range(6):
        actions[q] = word[t % 3]
        q = int(dfa.delta[q, word[t % 3]])
    policy = GreedyPolicy(actions, (dfa,))
    assert evaluator.value(policy) == pytest.approx(evaluator.optimal)
    assert evaluator.returns(policy, 3, seed=0) == pytest.approx([evaluator.optimal] * 3)


def test_steps_to_and_iqm():
    assert steps_to([(1, 0.96), (2, 0.5), (3, 0.95), (4, 1.0)]) == 3
    assert steps_to([(1, 0.2)]) == math.inf
    assert steps_to([(1, 0.2), (2, math.nan)]) == math.inf
    values = [5.0, 1.0, 2.0, 3.0, 4.0, 100.0, -100.0, 6.0]
    assert interquartile_mean(values) == pytest.approx(np.mean([2.0, 3.0, 4.0, 5.0]))


def test_the_bootstrap_is_stratified_by_task():
    # Task A's runs all score 0 and task B's all 1: a stratified resample always
    # holds four of each (IQM 0.5); pooled resampling would not.
    iqm, low, high = iqm_interval([[0.0] * 4, [1.0] * 4])
    assert (iqm, low, high) == (0.5, 0.5, 0.5)
    iqm, low, high = iqm_interval([[0.0] * 4 + [1.0] * 4])
    assert iqm == 0.5 and low < 0.5 < high
    assert math.isnan(iqm_interval([[1.0]])[1])


def test_curve_intervals_are_each_checkpoints_bootstrap():
    # One bootstrap for all checkpoints: at each, the IQM is the pooled runs'
    # and the interval holds it; a checkpoint where every run scores alike
    # has no width; the one-checkpoint case is iqm_interval itself.
    rng = np.random.default_rng(0)
    a, b = rng.random((6, 5)), rng.random((4, 5))
    b[:, 2] = a[:, 2] = 0.25
    iqm, low, high = iqm_intervals([a, b], resamples=500, seed=1)
    for i in range(5):
        assert iqm[i] == pytest.approx(interquartile_mean(np.concatenate([a[:, i], b[:, i]])))
    assert (low <= iqm + 1e-12).all() and (iqm <= high + 1e-12).all() and (low < high).sum() == 4
    assert low[2] == high[2] == 0.25
    one = iqm_intervals([a[:, :1], b[:, :1]], resamples=500, seed=1)
    assert tuple(float(x[0]) for x in one) == iqm_interval(
        [a[:, 0], b[:, 0]], resamples=500, seed=1
    )
    assert np.isnan(iqm_intervals([a[:1]])[1]).all()


def test_steps_table_ranks_unreached_runs_last_and_compares_to_the_oracle():
    def rows(agent, curves):
        return [
            {"task": "t", "agent": agent, "run": run, "step": (i + 1) * 10, "normalised": v}
            for run, curve in enumerate(curves)
            for i, v in enumerate(curve)
        ]

    table = steps_table(
        rows("rmax+oracle", [[1, 1, 1], [0, 1, 1], [1, 1, 1]])
        + rows("rmax+edsm", [[0, 0, 1], [0, 1, 1], [0, 0, 0]])
    )
    oracle, edsm = table
    assert (oracle["median"], oracle["reached"], oracle["ratio"]) == (10, 3, 1.0)
    assert (edsm["median"], edsm["high"], edsm["reached"]) == (30, math.inf, 2)
    assert edsm["ratio"] == 3.0


@pytest.mark.parametrize(
    "path", sorted((Path(__file__).resolve().parents[1] / "specs" / "experiments").glob("*.toml"))
)
def test_every_shipped_config_is_valid_in_full_and_quick(path):
    full, quick = load_config(path), load_config(path, quick=True)
    assert full.tasks and full.agents and quick.runs <= full.runs
    assert quick.steps <= full.steps


def test_a_config_sets_an_optional_option_to_none_with_the_string_none(tmp_path):
    from nmrl.agents.registry import make

    path = tmp_path / "c.toml"
    path.write_text(TINY + '\n[options.edsm]\nlength_factor = "none"\n')
    config = load_config(path)
    options = config.options_for("rmax+edsm")
    assert options["length_factor"] == "none"
    env = gym.make("nmrl/NonMarkovianBandit-v0", reward_spec="bandit/reward1")
    agent = make("rmax+edsm", env, **options)
    assert agent.source.options.length_factor is None
    path.write_text(TINY + '\n[options.edsm]\nlength_factor = "never"\n')
    with pytest.raises(ConfigError, match=r'length_factor.*"none" in a config'):
        load_config(path)
