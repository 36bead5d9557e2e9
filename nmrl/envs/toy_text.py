"""gymnasium's toy-text environments as nmrl tabular models, with labels.

FrozenLake, CliffWalking and Taxi expose their exact dynamics as a table
``P[s][a] = [(probability, next state, reward, done), …]``. :func:`from_toy_text`
reads it into a :class:`~nmrl.envs.TabularModel`, labels every transition
with a function of it, and returns an environment that steps by that model
(:class:`ToyTextWorld`): the exact solver and the agents' compiled path
then work on it, as on the built-in worlds.

Examples
--------
>>> from nmrl.envs import NMRReward
>>> from nmrl.solve import optimal_value
>>> def label(s, action, s2, info):
...     return "goal" if s2 == 15 else "ice"
>>> env = from_toy_text("FrozenLake-v1", label, ["ice", "goal"], is_slippery=False)
>>> env = NMRReward(env, "alphabet events { ice goal } reward r = 10 regex { any* goal }")
>>> round(optimal_value(env, gamma=0.9), 4)  # the goal in six steps: (1 + 10) * 0.9 ** 5
6.4954
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from nmrl.automata import Alphabet
from nmrl.envs.labelling import Labelling, alphabet_of
from nmrl.envs.tabular import ModelEnv, TabularModel, make_model
from nmrl.errors import NmrlError

__all__ = ["ToyTextWorld", "from_toy_text", "model_of_toy_text"]


def model_of_toy_text(
    env: gym.Env[Any, Any], labelling: Labelling, alphabet: Alphabet | Sequence[str]
) -> TabularModel:
    """The tabular model of a toy-text environment's table ``P``, labelled.

    Each transition ``(p, s2, r, done)`` of ``P[s][a]`` is one outcome;
    ``labelling(s, a, s2, {"prob": p})`` is its symbol; its effect is whether
    it changed the state. A state entered by a ``done`` transition is
    terminal.

    Raises
    ------
    NmrlError
        If the environment has no such table, a label is not in the alphabet,
        or ``done`` depends on more than the state entered.
    """
    world = env.unwrapped
    table = getattr(world, "P", None)
    space, actions = world.observation_space, world.action_space
    if not isinstance(table, dict):
        raise NmrlError(f"{type(world).__name__} has no transition table P")
    if not isinstance(space, spaces.Discrete) or not isinstance(actions, spaces.Discrete):
        raise NmrlError("a toy-text environment has Discrete observations and actions")
    labels_of = alphabet_of(alphabet)
    n, k = int(space.n), int(actions.n)
    width = max(len(table[s][a]) for s in range(n) for a in range(k))
    successors = np.tile(np.arange(n)[:, None, None], (1, k, width))
    probabilities = np.zeros((n, k, width))
    rewards = np.zeros((n, k, width))
    labels = np.zeros((n, k, width), dtype=np.int64)
    effects = np.zeros((n, k, width), dtype=bool)
    done_into: dict[int, bool] = {}
    for s in range(n):
        for a in range(k):
            for j, (p, s2, r, done) in enumerate(table[s][a]):
                s2 = int(s2)
                symbol = labelling(s, a, s2, {"prob": float(p)})
                if symbol not in labels_of:
                    raise NmrlError(
                        f"the labelling returned {symbol!r} for ({s}, {a}, {s2}), "
                        f"which is not a symbol of {labels_of!r}"
                    )
                if done_into.setdefault(s2, bool(done)) != bool(done):
                    raise NmrlError(f"entering state {s2} ends the episode only sometimes")
                successors[s, a, j] = s2
                probabilities[s, a, j] = p
                rewards[s, a, j] = r
                labels[s, a, j] = labels_of.index(symbol)
                effects[s, a, j] = s2 != s
            if len(table[s][a]) < width:  # padding outcomes of probability 0 keep the label
                labels[s, a, len(table[s][a]) :] = labels[s, a, 0]
    terminal = np.zeros(n, dtype=bool)
    for s2, done in done_into.items():
        terminal[s2] = done
    initial = np.asarray(getattr(world, "initial_state_distrib", np.eye(n)[0]), dtype=np.float64)
    return make_model(
        alphabet=labels_of,
        successors=successors,
        probabilities=probabilities,
        rewards=rewards,
        labels=labels,
        effects=effects,
        initial=initial / initial.sum(),
        terminal=terminal,
    )


class ToyTextWorld(ModelEnv):
    """A toy-text environment stepped by its labelled tabular model.

    The observations and actions are the original environment's; the
    dynamics are its table's, sampled by nmrl's rule (so its compiled path
    takes the same steps). Make one with :func:`from_toy_text`.

    Parameters
    ----------
    model : TabularModel
    name : str
        The original environment's name (for ``repr``).
    """

    metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012

    def __init__(self, model: TabularModel, name: str = "toy-text") -> None:
        super().__init__()
        self._toy_model = model
        self.name = name
        self.alphabet = model.alphabet
        self.observation_space: spaces.Space[Any] = spaces.Discrete(model.n_states)
        self.action_space: spaces.Space[Any] = spaces.Discrete(model.n_actions)

    def episode_model(self) -> TabularModel:
        return self._toy_model

    def tabular_model(self) -> TabularModel:
        """The model (the same for every episode, also before the first reset)."""
        return self._toy_model

    def observation_of(self, state: int) -> int:
        return state

    def encode(self, observation: Any) -> int:
        return int(observation)

    def __repr__(self) -> str:
        return f"<ToyTextWorld {self.name}: {self._toy_model!r}>"


def from_toy_text(
    env: str | gym.Env[Any, Any],
    labelling: Labelling,
    alphabet: Alphabet | Sequence[str],
    *,
    max_episode_steps: int | None = None,
    **kwargs: Any,
) -> gym.Env[Any, Any]:
    """A toy-text environment as a labelled :class:`ToyTextWorld` with its step limit.

    Parameters
    ----------
    env : str or gymnasium.Env
        A gymnasium id (``"FrozenLake-v1"``, ``"CliffWalking-v1"``,
        ``"Taxi-v4"``) or an environment made from one.
    labelling : callable
        ``labelling(s, a, s2, info)``: the symbol of the transition from
        state ``s`` by action ``a`` into ``s2`` (``info`` holds its ``prob``).
    alphabet : Alphabet or sequence of str
        The symbols it returns.
    max_episode_steps : int, optional
        The step limit (by default the id's registered one).
    **kwargs
        Passed to ``gymnasium.make`` with an id (``is_slippery=False``, ``map_name=``).

    Returns
    -------
    gymnasium.Env
        The world, in a ``TimeLimit`` if it has a step limit.
    """
    try:
        made = gym.make(env, **kwargs) if isinstance(env, str) else env
    except (gym.error.Error, TypeError) as err:
        raise NmrlError(f"cannot make the toy-text environment {env!r}: {err}") from None
    limit = max_episode_steps
    if limit is None and made.spec is not None:
        limit = made.spec.max_episode_steps
    name = made.spec.id if made.spec is not None else type(made.unwrapped).__name__
    world: gym.Env[Any, Any] = ToyTextWorld(model_of_toy_text(made, labelling, alphabet), name)
    return gym.wrappers.TimeLimit(world, limit) if limit else world
