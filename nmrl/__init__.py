"""nmrl: reinforcement learning with non-Markovian rewards.

Reward conditions are written as regular expressions, LTLf or pure-past LTL
formulas in spec files and compiled to minimal DFAs.

``import nmrl`` imports none of numpy, lark, gymnasium or numba: each name
below is imported when it is first used. nmrl's environments are registered
with gymnasium as soon as both are imported, in either order.

Examples
--------
>>> import nmrl
>>> spec = nmrl.load_spec("bandit/reward1")
>>> spec.rewards["four_then_three"].dfa.accepts(("a1", "a1", "a1", "a1", "a3"))
True
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from collections.abc import Sequence
    from importlib.abc import Loader
    from importlib.machinery import ModuleSpec
    from types import ModuleType

    from nmrl import agents, envs, solve
    from nmrl._files import input_limit, max_input_bytes
    from nmrl.automata import DFA, Alphabet
    from nmrl.errors import NmrlError
    from nmrl.spec import Reward, Spec, load_spec, parse_spec

__version__ = "0.1.0"

#: The names ``nmrl`` offers, and the modules they come from.
_FROM = {
    "DFA": "nmrl.automata",
    "Alphabet": "nmrl.automata",
    "NmrlError": "nmrl.errors",
    "Reward": "nmrl.spec",
    "Spec": "nmrl.spec",
    "load_spec": "nmrl.spec",
    "parse_spec": "nmrl.spec",
    "input_limit": "nmrl._files",
    "max_input_bytes": "nmrl._files",
}
_MODULES = ("agents", "envs", "solve")


def __getattr__(name: str) -> Any:
    if name in _MODULES:
        value: Any = importlib.import_module(f"nmrl.{name}")
    elif name in _FROM:
        value = getattr(importlib.import_module(_FROM[name]), name)
    else:
        raise AttributeError(f"module 'nmrl' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


# (Neither class derives from importlib.abc's: importing it takes longer
# than the rest of ``import nmrl``.)
class _RegisterAfter:
    """Gymnasium's own loader, then the registration of nmrl's environments."""

    def __init__(self, loader: Loader, finder: _WhenGymnasiumLoads) -> None:
        self._loader, self._finder = loader, finder

    def __getattr__(self, name: str) -> Any:  # its resource reader, source, ...
        return getattr(self._loader, name)

    def create_module(self, spec: ModuleSpec) -> ModuleType | None:
        return self._loader.create_module(spec)

    def exec_module(self, module: ModuleType) -> None:
        self._loader.exec_module(module)
        if self._finder in sys.meta_path:
            sys.meta_path.remove(self._finder)
        importlib.import_module("nmrl.envs")  # registers them


class _WhenGymnasiumLoads:
    """Registers nmrl's environments once gymnasium is imported. It stays on
    ``sys.meta_path`` until then: a look-up that imports nothing, such as
    ``importlib.util.find_spec("gymnasium")``, leaves it there."""

    def __init__(self) -> None:
        self._looking = False

    def find_spec(
        self, fullname: str, path: Sequence[str] | None, target: ModuleType | None = None
    ) -> ModuleSpec | None:
        if fullname != "gymnasium" or self._looking:
            return None
        self._looking = True
        try:
            spec = importlib.util.find_spec(fullname)  # as the other finders see it
        finally:
            self._looking = False
        if spec is not None and spec.loader is not None:
            spec.loader = _RegisterAfter(spec.loader, self)  # type: ignore[assignment]
        return spec


if "gymnasium" in sys.modules:
    importlib.import_module("nmrl.envs")
else:
    sys.meta_path.insert(0, _WhenGymnasiumLoads())

__all__ = [
    "DFA",
    "Alphabet",
    "NmrlError",
    "Reward",
    "Spec",
    "__version__",
    "agents",
    "envs",
    "input_limit",
    "load_spec",
    "max_input_bytes",
    "parse_spec",
    "solve",
]
