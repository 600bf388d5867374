"""The library's own exception types.

Every bad input raises one of these with a message that names the value and what was
expected. All derive from :class:`HrcoptError`, itself a
``ValueError``, so a caller can catch one type; the command line prints the message on one
line and exits with status 2.
"""

from __future__ import annotations


class HrcoptError(ValueError):
    """Base class of every error raised by hrcopt for bad input."""


class InvalidProbabilityError(HrcoptError):
    """A probability outside [0, 1], or a distribution that does not sum to 1."""


class InvalidDurationError(HrcoptError):
    """A negative, non-finite or non-numeric action duration."""


class UnknownActionError(HrcoptError):
    """An action name that the agent cannot perform."""


class UnknownNameError(HrcoptError):
    """A name (case, method, strategy, metric, task...) that is not registered."""


class InvalidGameError(HrcoptError):
    """A game, tree or grid that is malformed (empty, ragged, inconsistent)."""


class ScenarioError(HrcoptError):
    """A scenario file that cannot be read; the message names the file and the key."""


class InvalidStateError(InvalidGameError):
    """A task's state written as plain data (JSON) that is not one of the task's states: an
    unknown key, a value of the wrong type or out of range."""
