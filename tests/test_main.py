"""``python -m hrcopt`` is the ``hrcopt`` command."""

import subprocess
import sys


def test_python_dash_m_hrcopt_runs_the_command_line():
    """Figure 4 under C2 (Eq. 13): after the human's g the robot waits, U(g) = U(c) = -4/3."""
    done = subprocess.run([sys.executable, "-m", "hrcopt", "decide", "--human-action", "g", "--case", "C2"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines()[0] == "case C2: human g -> robot w", done.stdout
    assert "U(robot g) = -1.3333" in done.stdout, done.stdout
