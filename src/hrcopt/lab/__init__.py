"""The paper's experiment (Sec. 5.3, Supplementary Sec. 2) without a lab: the table, the printed
board, the cubes and the robot's camera simulated in MuJoCo, played through the same robot loop,
perception and decision path as a real session (:mod:`hrcopt.robot`), recorded in the study
database.

* :mod:`hrcopt.lab.scene`: the scene in MJCF, built from the puzzle's board file, with the
  calibration file of each of its cameras;
* :mod:`hrcopt.lab.simulation`: the scene running (its clock, where the cubes stand, what a
  camera sees);
* :mod:`hrcopt.lab.robot`: the ``sim`` robot backend, which carries out the loop's decisions in
  the scene;
* :mod:`hrcopt.lab.participant`: a participant who moves the cubes as a script says.

MuJoCo is the ``lab`` extra (``pip install -e '.[lab]'``); it renders offscreen with
``MUJOCO_GL=egl``.
"""
