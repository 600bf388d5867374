"""Human behaviour models (one protocol: a model gives action probabilities or actions)."""

from hrcopt.humans.model import HUMAN_ACTIONS, HumanModel, paper_grid

__all__ = ["HUMAN_ACTIONS", "HumanModel", "paper_grid"]
