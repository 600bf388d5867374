"""Real collaboration sessions (Sec. 5.3): puzzles, the protocol and its turns, storage in
SQLite, export and the analysis of Table 3 and Figure 5. The web service and the command line
are thin shells over this package."""

from hrcopt.study.decisions import PAPER_STUDY_DURATIONS, RobotSetting, decide
from hrcopt.study.puzzles import Cube, InvalidMoveError, Puzzle, PuzzleBoard, RobotMove, load_puzzle, load_puzzles
from hrcopt.study.session import SessionNotFoundError, SessionStateError, Study, StudySettings, TurnResult
from hrcopt.study.storage import StorageError, StudyStore

__all__ = [
    "PAPER_STUDY_DURATIONS", "Cube", "InvalidMoveError", "Puzzle", "PuzzleBoard", "RobotMove", "RobotSetting",
    "SessionNotFoundError", "SessionStateError", "StorageError", "Study", "StudySettings", "StudyStore", "TurnResult",
    "decide", "load_puzzle", "load_puzzles",
]
