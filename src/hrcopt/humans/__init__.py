"""Human behaviour models: one protocol (:class:`HumanBehaviour`: the probability of each of a
human's actions in a state), the fixed model of any task (:class:`ActionDistribution`; the
assembly task's :class:`~hrcopt.tasks.assembly.HumanModel` (I1, I2, I3) is one) and learned
ones (:mod:`hrcopt.humans.bayesian`); and the grid of fixed ones a study sweeps (Sec. 5.4.3,
:func:`simplex_points`)."""

from hrcopt.humans.model import ActionDistribution, HumanBehaviour, inverse_draw, simplex_points

__all__ = ["ActionDistribution", "HumanBehaviour", "inverse_draw", "simplex_points"]
