"""Labels for any gymnasium environment, from a function of the transition.

A reward spec reads one symbol per step. :class:`Labelled` puts it in
``info["label"]`` for an environment that emits none (FrozenLake, MiniGrid,
your own), from a function of the transition: the observation before the
step, the action, the observation after it and the step's ``info``.
:func:`~nmrl.envs.from_toy_text` goes further for gymnasium's toy-text
environments: it reads their transition tables into a tabular model, so that
the solver and the agents' compiled path work on them too.

Examples
--------
>>> import gymnasium as gym
>>> from nmrl.envs import NMRReward
>>> def label(obs, action, next_obs, info):
...     return "goal" if next_obs == 15 else "ice"
>>> env = Labelled(gym.make("FrozenLake-v1", is_slippery=False), label, ["ice", "goal"])
>>> env = NMRReward(env, "alphabet events { ice goal } reward r = 1 regex { ice* goal }")
>>> _ = env.reset(seed=0)
>>> [env.step(a)[4]["label"] for a in (1, 1, 2)]
['ice', 'ice', 'ice']
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, SupportsFloat

import gymnasium as gym

from nmrl.automata import Alphabet
from nmrl.errors import NmrlError

__all__ = ["Labelled", "Labelling", "alphabet_of"]

#: A labelling: (observation, action, next observation, info) -> a symbol.
Labelling = Callable[[Any, Any, Any, dict[str, Any]], Any]


def alphabet_of(alphabet: Alphabet | Sequence[str]) -> Alphabet:
    """An alphabet, or the event alphabet of some names."""
    return alphabet if isinstance(alphabet, Alphabet) else Alphabet.events(list(alphabet))


class Labelled(gym.Wrapper[Any, Any, Any, Any], gym.utils.RecordConstructorArgs):
    """Put ``labelling(obs, action, next_obs, info)`` in each step's ``info["label"]``.

    Parameters
    ----------
    env : gymnasium.Env
        Any environment.
    labelling : callable
        The step's symbol from the transition: an event name, or for a
        ``propositions`` alphabet a set of proposition names.
    alphabet : Alphabet or sequence of str
        The symbols it returns (names: an ``events`` alphabet).

    Raises
    ------
    NmrlError
        At a step whose symbol is not in the alphabet (naming it).
    """

    def __init__(
        self,
        env: gym.Env[Any, Any],
        labelling: Labelling,
        alphabet: Alphabet | Sequence[str],
    ) -> None:
        gym.utils.RecordConstructorArgs.__init__(self, labelling=labelling, alphabet=alphabet)
        gym.Wrapper.__init__(self, env)
        self.labelling = labelling
        self.alphabet = alphabet_of(alphabet)
        self._observation: Any = None

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(seed=seed, options=options)
        self._observation = obs
        return obs, info

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        label = self.labelling(self._observation, action, obs, info)
        if label not in self.alphabet:
            raise NmrlError(
                f"the labelling returned {label!r}, which is not a symbol of {self.alphabet!r}"
            )
        info["label"] = label
        self._observation = obs
        return obs, reward, terminated, truncated, info
