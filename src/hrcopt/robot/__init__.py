"""The robot's side of the real experiment (Supplementary Sec. 2, Fig. S1): the human ends a
turn; the robot's camera sees the ArUco markers on the cubes; their positions give the state of
the puzzle and the human's action; the decision function chooses the robot's action; the robot
says that it passes, or speaks and points at the cube to move.

* :mod:`hrcopt.robot.board`: the printed board and cube stickers (one data file per puzzle);
* :mod:`hrcopt.robot.perception`: from an image to the puzzle state, and the human's action;
* :mod:`hrcopt.robot.files`: images and the JSON documents (states, calibrations) read and written;
* :mod:`hrcopt.robot.camera`: image sources (a folder of images, an OpenCV device);
* :mod:`hrcopt.robot.synthetic`: a synthetic camera that renders a state, with its truth;
* :mod:`hrcopt.robot.loop`: the turn loop of Fig. S1, recorded in the study database;
* :mod:`hrcopt.robot.recording`: a session recorded as MCAP (ROS 2 messages), and replayed;
* :mod:`hrcopt.robot.node`: the ROS node's session, topics and parameters over a transport;
* :mod:`hrcopt.robot.ros_node`: the ``hrcopt-ros`` node (ROS 1);
* :mod:`hrcopt.robot.ros2_node`: the ``hrcopt-ros2`` node (ROS 2);
* :mod:`hrcopt.robot.nao`: a Nao robot through NAOqi (``qi``).

OpenCV, rospy, rclpy, qi and mcap are imported by the modules that need them, never here.
"""
