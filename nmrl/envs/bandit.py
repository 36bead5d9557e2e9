"""The non-Markovian multi-armed bandit of Gaon & Brafman (2020), section 5."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces

from nmrl.automata import Alphabet
from nmrl.envs.tabular import ModelEnv, TabularModel, make_model
from nmrl.errors import NmrlError

__all__ = ["NonMarkovianBandit"]


class NonMarkovianBandit(ModelEnv):
    """N arms, one state; the reward comes from the spec.

    Each step pulls one arm and emits its name as the label (``a1`` … ``aN``
    in ``info["label"]``). The environment itself pays nothing: the reward
    schemes of the paper are reward specs (``specs/bandit/reward1-4.nmr``),
    paid by :class:`~nmrl.envs.NMRReward` — ``gym.make`` with
    ``reward_spec=`` adds it. Every pull has an effect. Episodes last 20
    pulls (the paper's), by the registration's ``max_episode_steps``.

    Parameters
    ----------
    n_arms : int
        The number of arms (4 in the paper).

    Examples
    --------
    >>> env = NonMarkovianBandit()
    >>> env.reset(seed=0)
    (0, {})
    >>> env.step(2)
    (0, 0.0, False, False, {'label': 'a3', 'effect': True})
    """

    metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012
    #: The discount factor of the paper's bandit experiments.
    default_discount = 0.99

    def __init__(self, n_arms: int = 4) -> None:
        super().__init__()
        if isinstance(n_arms, bool) or not isinstance(n_arms, int) or n_arms < 1:
            raise NmrlError(f"n_arms must be an integer of at least 1, not {n_arms!r}")
        self.n_arms = n_arms
        self.alphabet = Alphabet.events([f"a{i + 1}" for i in range(n_arms)])
        self.observation_space: spaces.Space[Any] = spaces.Discrete(1)
        self.action_space: spaces.Space[Any] = spaces.Discrete(n_arms)
        k = n_arms
        self._bandit = make_model(
            alphabet=self.alphabet,
            successors=np.zeros((1, k, 1)),
            probabilities=np.ones((1, k, 1)),
            rewards=np.zeros((1, k, 1)),
            labels=np.arange(k).reshape(1, k, 1),
            effects=np.ones((1, k, 1)),
            initial=np.ones(1),
            terminal=np.zeros(1),
        )

    def episode_model(self) -> TabularModel:
        """The exact model: one state, each arm emits its own label."""
        return self._bandit

    def tabular_model(self) -> TabularModel:
        """The exact model (the same for every episode, also before the first reset)."""
        return self._bandit

    def observation_of(self, state: int) -> int:
        return 0

    def encode(self, observation: Any) -> int:
        """The index of an observation in the tabular model (always 0)."""
        return 0

    def action_for_label(self, label: str) -> int | None:
        """The action that emits ``label`` (the arm of that name), or None.

        Examples
        --------
        >>> NonMarkovianBandit().action_for_label("a3")
        2
        """
        names = self.alphabet.names
        return names.index(label) if label in names else None
