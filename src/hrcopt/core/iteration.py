"""The iteration k of Sec. 3: the agents {N} with their feasible actions {A}^k (Eq. 3), the order
they act in, the task constraint {G} (Table 2 for the assembly task), the iteration time t that
scales the utility (Eq. 12), the named quantities reward rules read (Eq. 15's t_C1, t_C2), the
action probabilities of the agents modelled as stochastic (Sec. 5.4.1) and the task state E^k.
The utility function f_u that scores its profiles is :mod:`hrcopt.core.utility`'s."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any, Literal, Protocol

from hrcopt.core.agents import Agent, check_duration, duration_or_none
from hrcopt.core.memo import HashedKey, snapshot, value_key
from hrcopt.core.profiles import ActionProfile
from hrcopt.errors import InvalidGameError, InvalidProbabilityError

Order = Literal["sequential", "simultaneous"]


class Constraint(Protocol):
    """{G}: the task constraint. ``task_progress(profile, i)`` is G_{A_{i,a}} of agent i's
    action in the profile: 1 progression, 0 none, -1 regression (Table 2)."""

    def task_progress(self, profile: ActionProfile, agent: int) -> float: ...


def check_probabilities(probabilities: Mapping[str, float], what: str) -> dict[str, float]:
    """Validate a discrete distribution: each value in [0, 1], the sum 1 (to 1e-9)."""
    out: dict[str, float] = {}
    for name, p in probabilities.items():
        try:
            value = float(p)
        except (TypeError, ValueError):
            raise InvalidProbabilityError(f"{what}: P({name}) must be a number in [0, 1], got {p!r}") from None
        if not 0.0 <= value <= 1.0:  # NaN fails it too
            raise InvalidProbabilityError(f"{what}: P({name}) must be in [0, 1], got {p!r}")
        out[name] = value
    total = sum(out.values())
    if abs(total - 1.0) > 1e-9:
        raise InvalidProbabilityError(f"{what}: probabilities must sum to 1, got {total:g} from {out}")
    return out


def _checked_quantities(quantities: Mapping[str, float]) -> dict[str, float]:
    out = {}
    for name, value in dict(quantities).items():
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise InvalidGameError(f"quantity {name!r} must be a number, got {value!r}")
        out[str(name)] = float(value)
    return out


@dataclass(frozen=True, eq=False)
class Iteration:
    """The situation at iteration k: the agents {N} with their feasible actions {A}^k (Eq. 3),
    the order in which they act, the task constraint {G}, the iteration time t used as the
    utility's scale (Eq. 12), named quantities that reward rules may read (e.g. t_C1, t_C2 of
    Eq. 15), for agents modelled as stochastic their action probabilities (these become
    chance nodes in the game tree), and the task state E^k it is played in (None for an
    iteration on its own, such as Figure 4's).

    The constraint is kept as given when it is a value (hashable with a hash of its own, e.g.
    a frozen dataclass), else as a deep copy made here (:func:`hrcopt.core.memo.snapshot`):
    changing the object given afterwards changes neither this iteration nor what was computed
    from it, and an iteration built from the changed object gets its own utilities. Quantities
    and behaviour are copied too; treat an iteration's attributes as read-only.

    Two iterations are equal when everything but the state is: the paper's iteration is the
    same every turn (Sec. 5.1.2), so a decision made in one state holds in every state whose
    iteration is equal (a method that plans ahead, such as Bellman's, also looks at the state).
    The hash and :attr:`structure` are computed once, when first asked (a decision for new
    durations asks neither); :meth:`with_state`, :meth:`with_quantities` and
    :meth:`with_behaviour` validate only what they change."""

    agents: tuple[Agent, ...]
    constraint: Constraint
    iteration_time: float
    order: Order = "sequential"
    quantities: Mapping[str, float] = field(default_factory=dict)
    behaviour: Mapping[str, Mapping[str, float]] = field(default_factory=dict)
    state: Any = None

    def __post_init__(self) -> None:
        d = self.__dict__  # a frozen dataclass's own attributes, set once here
        agents = d["agents"] = tuple(self.agents)
        if not agents:
            raise InvalidGameError("an iteration needs at least one agent")
        names = tuple([a.name for a in agents])
        if len(set(names)) != len(names):
            raise InvalidGameError(f"agent names must be unique, got {list(names)}")
        if self.order not in ("sequential", "simultaneous"):
            raise InvalidGameError(f"order must be 'sequential' or 'simultaneous', got {self.order!r}")
        t = check_duration(self.iteration_time, "iteration time t")
        if t <= 0:
            raise InvalidGameError(f"iteration time t must be > 0 s, got {self.iteration_time!r}")
        d["iteration_time"] = t
        d["quantities"] = _checked_quantities(self.quantities) if self.quantities else {}
        d["behaviour"] = self._checked_behaviour(self.behaviour) if self.behaviour else {}
        constraint = d["constraint"] = snapshot(self.constraint)  # a constraint that is not a value: the iteration's own copy
        d["_names"] = names
        d["_constraint_key"] = value_key(constraint)
        d["_structure"] = None  # made when first asked (:attr:`structure`)
        d["_robots"] = tuple([i for i, a in enumerate(agents) if a.kind == "robot"])
        d["_key"] = None  # computed when the iteration is first hashed or compared

    def _checked_behaviour(self, behaviour: Mapping[str, Mapping[str, float]]) -> dict[str, dict[str, float]]:
        checked = {}
        for agent_name, probs in behaviour.items():
            agent = self.agent(agent_name)
            names = agent.action_names
            for action in probs:
                if action not in names:
                    agent.action(action)  # raises, naming the agent's actions
            checked[agent_name] = check_probabilities(probs, f"behaviour of {agent_name!r}")
        return checked

    def _keyed(self) -> tuple:
        key = self._key  # type: ignore[attr-defined]
        if key is None:
            source = self.__dict__.get("_key_of")
            if source is not None:  # a copy in another state: the key of the iteration it was made from, made there once
                key, seed = source._keyed(), source._hash
            else:
                quantities, behaviour = self.quantities, self.behaviour
                key = (self.structure, self.iteration_time,
                       tuple(sorted(quantities.items())) if quantities else (),
                       tuple([(a, tuple(p.items())) for a, p in behaviour.items()]) if behaviour else ())
                seed = hash(key)
            object.__setattr__(self, "_key", key)
            object.__setattr__(self, "_hash", seed)
        return key

    def _derive(self, **changes: Any) -> Iteration:
        """A copy with ``changes`` (already validated). What the changes leave as they were is
        made once for the copies of an iteration, when first asked: the structure of a copy
        with the same agents (:attr:`structure`), the key of a copy in another state
        (:meth:`_keyed`); they are then one object, compared at once."""
        keep_key = "state" in changes and len(changes) == 1
        mine = self.__dict__
        new = object.__new__(Iteration)
        d = new.__dict__
        d.update(mine)
        d.pop("_derived", None)
        d.pop("_durations_base", None)  # this iteration's (:meth:`with_durations`), not the copy's
        if "agents" in changes:  # the durations and the agents made when first read are the old agents'
            d.pop("_durations", None)
            d.pop("_agents_from", None)
        d.update(changes)
        if "_structure" in changes:
            d.pop("_structure_of", None)
        elif mine["_structure"] is None:
            d["_structure_of"] = mine.get("_structure_of") or self
        if not keep_key:
            d["_key"] = None
            d.pop("_key_of", None)
        elif mine["_key"] is None:
            d["_key_of"] = mine.get("_key_of") or self
        return new

    def __eq__(self, other: object) -> bool:
        if self is other:
            return True
        if not isinstance(other, Iteration):
            return False
        a, b = self._key or self._keyed(), other._key or other._keyed()  # type: ignore[attr-defined]
        return self._hash == other._hash and a == b  # type: ignore[attr-defined]

    def __hash__(self) -> int:
        if self._key is None:  # type: ignore[attr-defined]
            self._keyed()
        return self._hash  # type: ignore[attr-defined]

    @property
    def structure(self) -> HashedKey:
        """The agents, the constraint and the order: what the game tree's shape and the
        constraint values G (Table 2) of every profile depend on (not t, the quantities, the
        behaviour or the state). Made when first asked (a decision for new durations needs only
        :attr:`shape`, shared by every iteration derived by :meth:`with_durations`)."""
        found = self._structure  # type: ignore[attr-defined]
        if found is None:
            source = self.__dict__.get("_structure_of")
            found = source.structure if source is not None else HashedKey((self.agents, self._constraint_key, self.order))  # type: ignore[attr-defined]
            object.__setattr__(self, "_structure", found)
        return found

    @property
    def shape(self) -> HashedKey:
        """The agents' names and actions and the constraint: what the action profiles and their
        constraint values G (Table 2) depend on (not the durations, t, the quantities, the
        behaviour or the state)."""
        found = self.__dict__.get("_shape")
        if found is None:
            found = HashedKey((self.agent_names, tuple([a.action_names for a in self.agents]), self._constraint_key))  # type: ignore[attr-defined]
            object.__setattr__(self, "_shape", found)
        return found

    @property
    def agent_names(self) -> tuple[str, ...]:
        return self._names  # type: ignore[attr-defined]

    @property
    def robots(self) -> tuple[int, ...]:
        """The positions of the robot agents in the order."""
        return self._robots  # type: ignore[attr-defined]

    def agent(self, name: str) -> Agent:
        for a in self.agents:
            if a.name == name:
                return a
        raise InvalidGameError(f"no agent {name!r}; agents are {', '.join(self.agent_names)}")

    def index(self, name: str) -> int:
        """Position of agent ``name`` in the iteration's order."""
        return self.agent_names.index(self.agent(name).name)

    def profile(self, actions: tuple[str, ...]) -> ActionProfile:
        """The action profile (Eq. 5) of the given action names, checked against {A_i}."""
        if len(actions) != len(self.agents):
            raise InvalidGameError(f"expected {len(self.agents)} actions, one per agent, got {actions}")
        for agent, action in zip(self.agents, actions):
            agent.action(action)
        return ActionProfile(self.agent_names, tuple(actions))

    def partial_profile(self, actions: tuple[str, ...]) -> ActionProfile:
        """The profile of the agents who acted so far (the first ``len(actions)`` of the
        order): an iteration in which the task is completed before every agent acts."""
        if len(actions) > len(self.agents):
            raise InvalidGameError(f"expected at most {len(self.agents)} actions, got {actions}")
        for agent, action in zip(self.agents, actions):
            agent.action(action)
        return ActionProfile(self.agent_names[: len(actions)], tuple(actions))

    def duration(self, agent: int, action: str) -> float:
        """t_{A_{i,a}} of agent i's action."""
        return self.agents[agent].duration_of(action)

    def quantity(self, name: str) -> float:
        try:
            return float(self.quantities[name])
        except KeyError:
            raise InvalidGameError(
                f"the reward rule needs the quantity {name!r}; the iteration provides {sorted(self.quantities) or 'none'}"
            ) from None

    def with_state(self, state: Any) -> Iteration:
        """The same iteration played in task state ``state`` (equal to this one)."""
        return self._derive(state=state)

    def with_durations(self, durations: tuple[tuple[float, ...], ...], iteration_time: float, state: Any = None) -> Iteration:
        """The same iteration with the durations t_{A_{i,a}} of every agent's actions replaced,
        one tuple per agent in the order of its actions (checked by :meth:`Agent.checked_durations`),
        and the iteration time t of Eq. 12 they give, played in task state ``state``: a task's
        iteration for new durations, made from one it made before (everything else, the agents'
        names, kinds and actions, the constraint and the shape of its profiles and tree, this
        iteration's: they are not checked again). Its agents are made when first read
        (:meth:`Agent.with_durations`); a decision reads :attr:`durations` only."""
        base = self.__dict__.get("_durations_base") or self._durations_base()
        mine = base["_agents_from"]
        if len(durations) != len(mine):
            raise InvalidGameError(f"with_durations needs the durations of each of the {len(mine)} agents "
                                   f"({', '.join(self.agent_names)}), got {len(durations)}")
        checked = tuple(map(Agent.checked_durations, mine, durations))  # no comprehension's frame (Python 3.11)
        t = duration_or_none(iteration_time)
        if not t:  # refused, or 0 s (Eq. 12 divides by t)
            check_duration(iteration_time, "iteration time t")  # raises for a value it refuses
            raise InvalidGameError(f"iteration time t must be > 0 s, got {iteration_time!r}")
        new = object.__new__(Iteration)
        d = new.__dict__
        d.update(base)
        d["iteration_time"], d["state"], d["_durations"] = t, state, checked
        return new

    def _durations_base(self) -> dict[str, Any]:
        """The attributes of every iteration :meth:`with_durations` derives from this one but
        its time, state and durations, made once (what :meth:`_derive` would copy and change:
        the structure and the key made when first asked, the agents when first read, the
        shape computed here, the same for every one of them, kept)."""
        self.shape  # noqa: B018 - computed here once, copied with the attributes
        base = dict(self.__dict__)
        for name in ("_derived", "agents", "_structure_of", "_key_of", "_durations", "_agents_from"):
            base.pop(name, None)
        agents = self.__dict__.get("_agents_from") or self.agents
        base.update(_structure=None, _key=None, _agents_from=agents)
        self.__dict__["_durations_base"] = base
        return base

    def __getattr__(self, name: str) -> Any:
        """The agents of an iteration made by :meth:`with_durations`, made when first read
        (:meth:`Agent.with_durations` of the agents it was derived from; a decision reads
        :attr:`durations` only)."""
        d = self.__dict__
        if name == "agents" and "_agents_from" in d:
            found = d["agents"] = tuple([a.with_durations(t) for a, t in zip(d["_agents_from"], d["_durations"])])
            return found
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    @property
    def durations(self) -> tuple[tuple[float, ...], ...]:
        """t_{A_{i,a}} of every agent's actions, one tuple per agent in the order, each in the
        order of the agent's actions (:attr:`Agent.durations`)."""
        d = self.__dict__
        found = d.get("_durations")
        if found is None:
            found = d["_durations"] = tuple([a.durations for a in self.agents])
        return found

    def with_quantities(self, quantities: Mapping[str, float]) -> Iteration:
        """The same iteration with these named quantities added (or replaced)."""
        new = self._derive(quantities={**self.quantities, **_checked_quantities(quantities)})
        if not self.quantities:  # this iteration is the new one's without_quantities()
            object.__setattr__(new, "_derived", {("without_quantities",): self})
        return new

    def without_quantities(self) -> Iteration:
        """The same iteration with no named quantity."""
        if not self.quantities:
            return self
        return self.memo(("without_quantities",), lambda: self._derive(quantities={}))

    def memo(self, key: tuple, make: Callable[..., Any], *args: Any) -> Any:
        """What ``make(*args)`` derives from this iteration (a copy without quantities, a game
        tree), made once per iteration object: iterations are immutable. The same memo holds
        the utility tables of :meth:`UtilityFunction.utility_table`; a copy in another state
        starts with none."""
        d = self.__dict__
        memo = d.get("_derived")
        if memo is None:  # the iteration's first: nothing to look up
            memo = d["_derived"] = {}
            found = None
        else:
            found = memo.get(key)
        if found is None:
            found = memo[key] = make(*args)
        return found

    def with_actions(self, actions: Mapping[str, tuple[str, ...]]) -> Iteration:
        """The same iteration with these agents' feasible actions {A_i}^k (Eq. 3): a subset
        of theirs (the task's legal actions in the state), in the order given (the order a
        strategy breaks ties by). An agent with a behaviour keeps its probabilities over the
        actions left, renormalised (as the task's table draws a human's legal actions).
        Itself when nothing changes."""
        agents = []
        behaviour = dict(self.behaviour)
        for agent in self.agents:
            names = actions.get(agent.name)
            if names is None or tuple(names) == agent.action_names:
                agents.append(agent)
                continue
            if not names:
                raise InvalidGameError(f"agent {agent.name!r} has no feasible action in this state; expected at least one")
            agents.append(Agent(agent.name, agent.kind, tuple(agent.action(a) for a in names)))
            probs = behaviour.get(agent.name)
            if probs is not None:
                total = sum(probs.get(a, 0.0) for a in names)
                if total <= 0:
                    raise InvalidProbabilityError(f"the behaviour of {agent.name!r} gives no probability to any of its "
                                                  f"feasible actions {', '.join(names)}")
                behaviour[agent.name] = {a: probs.get(a, 0.0) / total for a in names}
        if all(a is b for a, b in zip(agents, self.agents)):
            return self
        return Iteration(tuple(agents), self.constraint, self.iteration_time, self.order, self.quantities, behaviour, self.state)

    def with_behaviour(self, behaviour: Mapping[str, Mapping[str, float]]) -> Iteration:
        """The same iteration with these agents' action probabilities (chance nodes)."""
        new = self._derive(behaviour={**self.behaviour, **self._checked_behaviour(behaviour)})
        if not self.behaviour and new.behaviour:  # this iteration is the new one's without_behaviour()
            object.__setattr__(new, "_derived", {("without_behaviour", frozenset(new.behaviour)): self})
        return new

    def without_behaviour(self, agents: Iterable[str] | None = None) -> Iteration:
        """The same iteration with the named agents (default: all) choosing instead of being
        drawn (no chance node)."""
        if not self.behaviour:
            return self
        drop = frozenset(self.behaviour) if agents is None else frozenset(agents)
        if drop.isdisjoint(self.behaviour):
            return self
        return self.memo(("without_behaviour", drop),
                          lambda: self._derive(behaviour={a: p for a, p in self.behaviour.items() if a not in drop}))
