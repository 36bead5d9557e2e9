"""Wrappers that pay non-Markovian rewards and expose the reward automata's states."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, SupportsFloat, TypeVar, cast

import gymnasium as gym
from gymnasium import spaces

from nmrl.automata import DFA, Alphabet, JointAutomaton, RewardMachine, task_union
from nmrl.envs.contract import MultiTaskEnv, alphabet_of, classes_of
from nmrl.envs.grids import NOTHING
from nmrl.envs.indexing import ObservationIndex
from nmrl.errors import AlphabetError, NmrlError, NmrlTypeError
from nmrl.spec import (
    Spec,
    is_machine_text,
    load_machine,
    load_spec,
    names_machine,
    parse_machine,
    parse_spec,
)

__all__ = [
    "NMRReward",
    "ProductObservation",
    "find_wrapper",
    "fit_spec",
    "joint_of",
    "machine_from",
    "spec_from",
    "tasks_machine",
]


W = TypeVar("W", bound=gym.Wrapper[Any, Any, Any, Any])


def find_wrapper(env: gym.Env[Any, Any], kind: type[W]) -> W | None:
    """The outermost wrapper of type ``kind`` around ``env``, or None.

    Examples
    --------
    >>> from nmrl.envs import NonMarkovianBandit
    >>> env = ProductObservation(NMRReward(NonMarkovianBandit(), "bandit/reward1"))
    >>> find_wrapper(env, NMRReward).reward_spec
    'bandit/reward1'
    >>> find_wrapper(NonMarkovianBandit(), NMRReward) is None
    True
    """
    current: Any = env
    while isinstance(current, gym.Wrapper):
        if isinstance(current, kind):
            return current
        current = current.env
    return None


def spec_from(reward_spec: str | Spec) -> Spec:
    """A spec from its text, a path, or a shipped name (``"bandit/reward1"``).

    Text is recognised by its braces; anything else is a path or a name.

    Examples
    --------
    >>> spec_from("bandit/reward3").alphabet.names
    ('a1', 'a2', 'a3', 'a4')
    >>> list(spec_from("alphabet events { a b } reward r = 1 regex { a b }").rewards)
    ['r']
    """
    if isinstance(reward_spec, Spec):
        return reward_spec
    if not isinstance(reward_spec, str):
        raise NmrlTypeError(
            f"reward_spec is a spec's text, path or name (a str), not {type(reward_spec).__name__}"
        )
    if "{" in reward_spec:
        return parse_spec(reward_spec)
    return load_spec(reward_spec)


def machine_from(reward_spec: str | RewardMachine, env: gym.Env[Any, Any]) -> RewardMachine | None:
    """The reward machine that ``reward_spec`` names, or None if it names a spec.

    A machine is a task file in the benchmarks' format or a ``.nmr`` file
    in nmrl's machine syntax: its text (:func:`nmrl.spec.is_machine_text`),
    its path, or a shipped one's name (``"office/t1"``,
    :func:`nmrl.spec.names_machine`). It is read over the environment's
    labels; in a task file, the label ``nothing`` of an events alphabet is
    the step on which no proposition holds (see
    :func:`nmrl.spec.parse_machine`).

    Examples
    --------
    >>> import nmrl
    >>> machine_from("office/t1", gym.make("nmrl/OfficeWorld-v0")).minimize().n_states
    3
    >>> machine_from("bandit/reward1", gym.make("nmrl/NonMarkovianBandit-v0")) is None
    True
    """
    if isinstance(reward_spec, RewardMachine):
        return reward_spec
    if not isinstance(reward_spec, str):
        return None
    return _machine_over(reward_spec, alphabet_of(env))


def _machine_over(reward_spec: str, labels: Alphabet | None) -> RewardMachine | None:
    """The machine ``reward_spec`` names, read over ``labels``; None if it names a spec."""
    nothing = (
        NOTHING
        if labels is not None and labels.kind == "events" and NOTHING in labels.names
        else None
    )
    if is_machine_text(reward_spec):
        return parse_machine(reward_spec, alphabet=labels, nothing=nothing)
    if "{" in reward_spec or not names_machine(reward_spec):
        return None
    return load_machine(reward_spec, alphabet=labels, nothing=nothing)


def tasks_machine(reward_specs: Sequence[str], env: gym.Env[Any, Any]) -> RewardMachine:
    """The reward machine of a multi-task world (:class:`~nmrl.envs.MultiTaskEnv`),
    from a spec or task file per task, in the order the episodes go through them.

    Each is read over the world's labels untagged (a task file as
    :func:`machine_from` reads it, a spec as its reward DFAs' machine) and
    the machines become one (:func:`~nmrl.automata.task_union`).

    Raises
    ------
    NmrlError
        If the environment is not a multi-task world of as many tasks.

    Examples
    --------
    >>> import nmrl
    >>> env = gym.make("nmrl/OfficeWorld-v0", tasks=2).unwrapped
    >>> machine = tasks_machine(["office/t1", "office/t2"], env)
    >>> machine.n_states  # a start, then each task's four states
    9
    >>> machine.minimize().n_states  # after the coffee (t1) or the mail (t2): the office next
    5
    """
    world = env.unwrapped
    if not isinstance(world, MultiTaskEnv):
        raise NmrlError(f"{type(world).__name__} is not a multi-task world: it has no tasks")
    if len(reward_specs) != world.tasks:
        raise NmrlError(
            f"{len(reward_specs)} reward specs for a world of {world.tasks} tasks: "
            "give one per task"
        )
    own, image = world.label_classes
    machines = []
    for reward_spec in reward_specs:
        machine = _machine_over(reward_spec, own)
        if machine is None:
            spec = spec_from(reward_spec)
            if spec.alphabet != own:
                raise AlphabetError(
                    f"the spec {reward_spec!r} is over {spec.alphabet.describe()}, but the "
                    f"world's labels are {own.describe()}"
                )
            machine = RewardMachine.from_joint(joint_of(spec))
        machines.append(machine)
    labels = alphabet_of(env)
    assert labels is not None  # a multi-task world has labels
    return task_union(machines, labels, image, world.label_tasks)


def fit_spec(env: gym.Env[Any, Any], spec: Spec) -> Spec:
    """``spec`` as it reads the labels of ``env``: the spec itself if it is over
    the labels' alphabet (or ``env`` declares none), read through the label
    classes (:meth:`~nmrl.spec.Spec.preimage`) if it is over theirs.

    Raises
    ------
    AlphabetError
        If it is over neither, naming the alphabets.

    Examples
    --------
    >>> fit_spec(gym.make("nmrl/RobotWorld-v0"), spec_from("bandit/reward1"))
    Traceback (most recent call last):
        ...
    nmrl.errors.AlphabetError: the spec bandit/reward1 is over events {a1 a2 a3 a4}, but ...
    >>> paper = gym.make("nmrl/RobotWorld-v0", labelling="paper")
    >>> len(fit_spec(paper, spec_from("robot_world/reward3")).alphabet)
    6301
    """
    labels = alphabet_of(env)
    if labels is None or labels == spec.alphabet:
        return spec
    classes = classes_of(env)
    if classes is not None and classes[0] == spec.alphabet:
        return spec.preimage(labels, classes[1])
    name = "" if spec.filename == "<string>" else f" {spec.filename}"
    also = f" (standing for {classes[0].describe()})" if classes is not None else ""
    raise AlphabetError(
        f"the spec{name} is over {spec.alphabet.describe()}, but the "
        f"environment's labels are {labels.describe()}{also}"
    )


def joint_of(spec: Spec) -> JointAutomaton:
    """A spec's reward DFAs as one joint automaton (names and values in the spec's order)."""
    rewards = list(spec.rewards.values())
    return JointAutomaton(
        spec.alphabet,
        [r.dfa for r in rewards],
        [r.value for r in rewards],
        [r.name for r in rewards],
    )


def _rewards_of(
    reward_spec: str | Sequence[str] | RewardMachine, env: gym.Env[Any, Any]
) -> tuple[RewardMachine | None, Spec | None, JointAutomaton]:
    """What a reward wrapper runs: the machine (None for a spec), the spec (None
    for a machine), and their joint automaton."""
    if isinstance(reward_spec, RewardMachine):
        return reward_spec, None, reward_spec.to_joint()
    if isinstance(reward_spec, list | tuple):  # one per task
        machine = tasks_machine(tuple(reward_spec), env)
        return machine, None, machine.to_joint()
    if not isinstance(reward_spec, str):  # a Spec, or spec_from's error for the wrong type
        spec = fit_spec(env, spec_from(cast(Any, reward_spec)))
        return None, spec, joint_of(spec)
    found = machine_from(reward_spec, env)
    if found is not None:
        return found, None, found.to_joint()
    spec = fit_spec(env, spec_from(reward_spec))
    return None, spec, joint_of(spec)


class _Tracker:
    """The joint state of a spec's reward DFAs as they read the labels."""

    def __init__(self, joint: JointAutomaton) -> None:
        self.joint = joint
        self._delta = joint.delta.tolist()
        self._index = joint.alphabet.index
        self.state = joint.initial

    def start(self, info: dict[str, Any]) -> None:
        """Back to the initial state; read the reset's label if the environment emits one."""
        self.state = self.joint.initial
        if "label" in info:
            self.read(info["label"])

    def read(self, label: Any) -> int:
        """Advance on one label; the new joint state."""
        try:
            symbol = self._index(label)
        except NmrlError as exc:
            raise NmrlError(
                f"the environment emitted a label the spec does not know: {exc}"
            ) from None
        self.state = int(self._delta[self.state][symbol])
        return self.state


def _label_of(info: dict[str, Any], where: str) -> Any:
    if "label" not in info:
        raise NmrlError(f"the environment's info has no 'label' at {where}: it emits no labels")
    return info["label"]


class NMRReward(gym.Wrapper[Any, Any, Any, Any], gym.utils.RecordConstructorArgs):
    """Pay the rewards of a spec from its DFAs run on the environment's labels.

    Each step the DFAs read ``info["label"]``; every reward whose DFA then
    accepts is paid its value. The step's reward is the environment's own
    reward plus those values. ``info`` gets ``env_reward`` (the environment's
    own), ``nmr_reward`` (the sum paid), ``nmr`` (the names of the rewards
    paid) and ``automaton_states`` (each DFA's state). If ``reset`` emits a
    label, the DFAs read it (nothing is paid for it).

    ``reward_spec`` may instead name a reward machine (a task file,
    :func:`machine_from`): it is run as its joint automaton
    (:meth:`~nmrl.automata.RewardMachine.to_joint`), which pays what the
    machine pays, and when the machine reaches a terminal state the episode
    terminates (unless ``terminate=False``; it then pays nothing more), with
    ``info["env_terminated"]`` saying whether the environment ended it too.

    Parameters
    ----------
    env : gymnasium.Env
        An environment that puts its labels in ``info["label"]``.
    reward_spec : str or sequence of str
        The spec: its text, a path, or a shipped name. Kept as given, so
        ``env.spec`` records it and ``gym.make(env.spec)`` rebuilds the wrapper.
        In a multi-task world, one per task (:func:`tasks_machine`).
    terminate : bool
        End the episode when a reward machine reaches a terminal state.

    Examples
    --------
    >>> from nmrl.envs import NonMarkovianBandit
    >>> env = NMRReward(NonMarkovianBandit(), "bandit/reward3")  # a3 a3 a2
    >>> _ = env.reset(seed=0)
    >>> [env.step(a)[1] for a in (2, 2, 1)]
    [0.0, 0.0, 1.0]
    >>> env.step(0)[4]["nmr"]
    ()
    >>> office = NMRReward(gym.make("nmrl/OfficeWorld-v0").unwrapped, "office/t1")
    >>> _ = office.reset(seed=0)
    >>> [office.step(a)[1:3] for a in (1, 1)]  # right onto a plant: task 1 fails
    [(0.0, False), (0.0, True)]
    """

    def __init__(
        self,
        env: gym.Env[Any, Any],
        reward_spec: str | Sequence[str] | RewardMachine,
        *,
        terminate: bool = True,
    ) -> None:
        if isinstance(reward_spec, list | tuple):
            reward_spec = tuple(reward_spec)
        gym.utils.RecordConstructorArgs.__init__(self, reward_spec=reward_spec, terminate=terminate)
        gym.Wrapper.__init__(self, env)
        self.reward_spec = reward_spec
        self.terminate = terminate
        self.machine, self._spec, self.joint = _rewards_of(reward_spec, env)
        self._tracker = _Tracker(self.joint)
        self._ends = self.joint.terminal.tolist() if self.joint.ending is not None else None
        self._fired = [self.joint.fired_names(q) for q in range(self.joint.n_states)]
        self._paid = self.joint.paid.tolist()

    @property
    def nmr_spec(self) -> Spec:
        """The spec whose rewards are paid.

        Raises
        ------
        NmrlError
            If the rewards come from a reward machine.
        """
        if self._spec is None:
            raise NmrlError(
                f"the rewards come from the reward machine {self.reward_spec!r}, not a spec: "
                "agents and the solver take specs only so far"
            )
        return self._spec

    @property
    def automata(self) -> tuple[DFA, ...]:
        """The reward DFAs, in the spec's order."""
        return self.joint.dfas

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(seed=seed, options=options)
        self._tracker.start(info)
        info["automaton_states"] = self.joint.states(self._tracker.state)
        return obs, info

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        q = self._tracker.read(_label_of(info, "step"))
        paid = self._paid[q]
        info["env_reward"] = float(reward)
        info["nmr_reward"] = paid
        info["nmr"] = self._fired[q]
        info["automaton_states"] = self.joint.states(q)
        if self._ends is not None and self.terminate and self._ends[q]:
            # The automaton ended the episode; the environment says whether it did too.
            info["env_terminated"] = bool(terminated)
            return obs, float(reward) + paid, True, False, info
        return obs, float(reward) + paid, terminated, truncated, info


class ProductObservation(gym.Wrapper[Any, Any, Any, Any], gym.utils.RecordConstructorArgs):
    """Append the reward DFAs' states to the observation: the oracle agents' view.

    The observation becomes ``(obs, q1, …, qn)`` (a ``Tuple`` space; for a
    reward machine, the states of its reward types' DFAs, the end of the
    episode's last, :meth:`~nmrl.automata.RewardMachine.to_joint`), or with
    ``flatten=True`` one ``Discrete`` index of the product, for a
    ``Discrete`` or ``MultiDiscrete`` inner space: ``obs_index * Q + q`` with
    ``q`` the joint state (:class:`~nmrl.automata.JointAutomaton`: the tuples
    of DFA states that some word reaches; the solver's numbering, so
    :meth:`~nmrl.solve.Evaluator.optimal_policy`'s actions index it).

    Parameters
    ----------
    env : gymnasium.Env
        An environment that emits labels in ``info["label"]``.
    reward_spec : str or sequence of str, optional
        The spec whose DFAs to track (one per task in a multi-task world); by default that of the
        :class:`NMRReward` wrapper below.
    flatten : bool
        Return one ``Discrete`` index instead of a tuple.

    Examples
    --------
    >>> import gymnasium as gym
    >>> import nmrl
    >>> bandit = gym.make("nmrl/NonMarkovianBandit-v0", reward_spec="bandit/reward3")
    >>> env = ProductObservation(bandit)
    >>> env.reset(seed=0)[0]
    (0, 0)
    >>> env.step(2)[0]
    (0, 1)
    >>> ProductObservation(env.env, flatten=True).observation_space
    Discrete(4)
    """

    def __init__(
        self,
        env: gym.Env[Any, Any],
        reward_spec: str | Sequence[str] | RewardMachine | None = None,
        *,
        flatten: bool = False,
    ) -> None:
        gym.utils.RecordConstructorArgs.__init__(self, reward_spec=reward_spec, flatten=flatten)
        gym.Wrapper.__init__(self, env)
        if reward_spec is None:
            try:
                reward_spec = env.get_wrapper_attr("reward_spec")
            except AttributeError:
                raise NmrlError(
                    "ProductObservation needs a reward_spec, or an NMRReward wrapper below it"
                ) from None
        self.reward_spec = reward_spec
        self.machine, _, joint = _rewards_of(reward_spec, env)
        if not flatten:  # the observation shows each DFA's state: every tuple is a state
            joint = JointAutomaton(
                joint.alphabet, joint.dfas, joint.values, joint.names, ending=joint.ending,
                reachable=False,
            )  # fmt: skip
        self.joint = joint
        self._tracker = _Tracker(self.joint)
        self._n_states = self.joint.n_states
        sizes = list(self.joint.sizes)
        self.flatten = flatten
        inner = env.observation_space
        if flatten:
            if not isinstance(inner, spaces.Discrete | spaces.MultiDiscrete):
                raise NmrlError(
                    f"flatten=True needs a Discrete or MultiDiscrete observation space, not {inner}"
                )
            self._index = ObservationIndex(inner)
            self.observation_space = spaces.Discrete(self._index.n * self._n_states)
        else:
            self.observation_space = spaces.Tuple([inner, *(spaces.Discrete(n) for n in sizes)])

    @property
    def automata(self) -> tuple[DFA, ...]:
        """The DFAs whose states are appended."""
        return self.joint.dfas

    def _product(self, obs: Any) -> Any:
        q = self._tracker.state
        if not self.flatten:
            return (obs, *self.joint.states(q))
        return self._index.product(obs, q, n_q=self._n_states)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(seed=seed, options=options)
        self._tracker.start(info)
        return self._product(obs), info

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._tracker.read(_label_of(info, "step"))
        return self._product(obs), reward, terminated, truncated, info
