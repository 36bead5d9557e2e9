"""The non-Markovian multi-armed bandit of Gaon & Brafman (2020), section 5."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from nmrl.automata import Alphabet
from nmrl.envs.tabular import TabularModel, make_model
from nmrl.errors import NmrlError

__all__ = ["NonMarkovianBandit"]


class NonMarkovianBandit(gym.Env[int, Any]):
    """N arms, one state, fixed-length episodes; the reward comes from the spec.

    Each step pulls one arm and emits its name as the label (``a1`` … ``aN``
    in ``info["label"]``). The environment itself pays nothing: the reward
    schemes of the paper are reward specs (``specs/bandit/reward1-4.nmr``),
    paid by :class:`~nmrl.envs.NMRReward` — ``gym.make`` with
    ``reward_spec=`` adds it. Every pull has an effect.

    Parameters
    ----------
    n_arms : int
        The number of arms (4 in the paper).
    horizon : int
        The episode length (20 in the paper); the episode is truncated then.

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

    def __init__(self, n_arms: int = 4, horizon: int = 20) -> None:
        if n_arms < 1:
            raise NmrlError(f"n_arms must be at least 1, not {n_arms}")
        if horizon < 1:
            raise NmrlError(f"horizon must be at least 1, not {horizon}")
        self.n_arms = n_arms
        self.horizon = horizon
        self.alphabet = Alphabet.events([f"a{i + 1}" for i in range(n_arms)])
        self.observation_space: spaces.Space[Any] = spaces.Discrete(1)
        self.action_space: spaces.Space[Any] = spaces.Discrete(n_arms)
        self._t = 0

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[int, dict[str, Any]]:
        super().reset(seed=seed)
        self._t = 0
        return 0, {}

    def step(self, action: Any) -> tuple[int, float, bool, bool, dict[str, Any]]:
        if not self.action_space.contains(action):
            raise NmrlError(f"action must be an arm in 0..{self.n_arms - 1}, not {action!r}")
        self._t += 1
        info = {"label": self.alphabet.names[int(action)], "effect": True}
        return 0, 0.0, False, self._t >= self.horizon, info

    def action_for_label(self, label: str) -> int | None:
        """The action that emits ``label`` (the arm of that name), or None.

        Examples
        --------
        >>> NonMarkovianBandit().action_for_label("a3")
        2
        """
        names = self.alphabet.names
        return names.index(label) if label in names else None

    def encode(self, observation: Any) -> int:
        """The index of an observation in the tabular model (always 0)."""
        return int(observation)

    def tabular_model(self) -> TabularModel:
        """The exact model: one state, each arm emits its own label."""
        k = self.n_arms
        return make_model(
            alphabet=self.alphabet,
            successors=np.zeros((1, k, 1)),
            probabilities=np.ones((1, k, 1)),
            rewards=np.zeros((1, k, 1)),
            labels=np.arange(k).reshape(1, k, 1),
            effects=np.ones((1, k, 1)),
            initial=np.ones(1),
            terminal=np.zeros(1),
            horizon=self.horizon,
        )
