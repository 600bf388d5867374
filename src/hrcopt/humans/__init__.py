"""Human behaviour models: one protocol (:class:`HumanBehaviour`: the probability of each of a
human's actions in a state), fixed models (the paper's :class:`HumanModel` (I1, I2, I3), an
:class:`ActionDistribution` for any task) and learned ones (:mod:`hrcopt.humans.bayesian`)."""

from hrcopt.humans.model import HUMAN_ACTIONS, ActionDistribution, HumanBehaviour, HumanModel, inverse_draw, paper_grid

__all__ = ["HUMAN_ACTIONS", "ActionDistribution", "HumanBehaviour", "HumanModel", "inverse_draw", "paper_grid"]
