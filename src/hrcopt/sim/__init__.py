"""Simulation over the task protocol (Sec. 5.4): the paired Monte Carlo engine, the exact
evaluator, the optimal and adaptive robots, for any task. (The paper's study of the assembly
task, its points and sweeps, is the task's own: :mod:`hrcopt.tasks.assembly`.)"""

from hrcopt.sim.engine import PlayedGames, paired_games, play_games, reference_games
from hrcopt.sim.exact import Evaluation, Evaluations, evaluate, evaluate_batch, evaluate_tables
from hrcopt.sim.result import PointResult

__all__ = ["Evaluation", "Evaluations", "PlayedGames", "PointResult", "evaluate", "evaluate_batch", "evaluate_tables", "paired_games",
           "play_games", "reference_games"]
