"""Experiments: configs, a resumable parallel sweep runner, tidy results, statistics, reports.

Examples
--------
>>> from nmrl.experiments import load_config, plans
>>> config = load_config("experiments/bandit", quick=True)
>>> config.agents[:3]
('qlearning', 'rmax', 'qlearning+oracle')
>>> plans(config)[0].steps == config.steps
True
"""

from nmrl.experiments.config import ExperimentConfig, Task, find_config, load_config, parse_config
from nmrl.experiments.results import COLUMNS, read_results, read_runs, write_results
from nmrl.experiments.runner import Progress, RunPlan, SweepSummary, plans, run_one, run_sweep
from nmrl.experiments.stats import interquartile_mean, iqm_interval, iqm_intervals, steps_to

__all__ = [
    "COLUMNS",
    "ExperimentConfig",
    "Progress",
    "RunPlan",
    "SweepSummary",
    "Task",
    "find_config",
    "interquartile_mean",
    "iqm_interval",
    "iqm_intervals",
    "load_config",
    "parse_config",
    "plans",
    "read_results",
    "read_runs",
    "run_one",
    "run_sweep",
    "steps_to",
    "write_results",
]
