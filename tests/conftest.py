"""Shared test settings: hypothesis profiles for CI and local development."""

import os
from collections.abc import Iterator

import pytest
from hypothesis import HealthCheck, settings

settings.register_profile(
    "ci",
    max_examples=150,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
settings.register_profile(
    "dev",
    max_examples=60,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
settings.register_profile(
    "thorough",
    max_examples=2000,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci" if os.environ.get("CI") else "dev"))


@pytest.fixture(scope="module", params=["interpreted", "compiled"])
def engine_path(request: pytest.FixtureRequest) -> Iterator[str]:
    """Run a module's tests on both paths of the automata engine.

    ``compiled`` sends every table, however small, to the numba kernels;
    ``interpreted`` keeps every table on the numpy and plain-Python code.
    """
    from nmrl.automata import _engine

    saved = _engine._KERNEL_CELLS, _engine._LOADED_KERNEL_CELLS
    never = 1 << 62
    if request.param == "compiled":
        _engine._KERNEL_CELLS = _engine._LOADED_KERNEL_CELLS = 0
    else:
        _engine._KERNEL_CELLS = _engine._LOADED_KERNEL_CELLS = never
    try:
        yield request.param
    finally:
        _engine._KERNEL_CELLS, _engine._LOADED_KERNEL_CELLS = saved
