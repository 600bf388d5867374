# The hrcopt-ros2 node's parameters at their defaults (docs/robot.md, section 5):
#     hrcopt-ros2 --ros-args --params-file hrcopt.yaml -p db:=study.sqlite
# Copy it, change what your session needs; a parameter given after it with -p wins.
/**:
  ros__parameters:
    task: assembly              # the printed puzzle; a scenario file's task: scenario
    scenario: ""                # a scenario file with a [task] table (the human's actions on ~human)
    puzzle: puzzle-2
    puzzles: ""                 # a directory of extra puzzle files
    metric_set: ""              # C1, C2, C3 (default C2), or a scenario's metric set (default the file's)
    human_times: [20.0, 0.0, 20.0]   # accounted human durations g, w, b (s)
    robot_times: [60.0, 20.0, 60.0]  # accounted robot durations g, w, c (s)
    # i1: 0.5                   # C3's human model (i1, i2)
    # i2: 0.3
    turn_limit: 20.0            # seconds per human turn
    db: study.sqlite
    session: ""                 # resume this open session of db
    image_topic: camera/image_raw
    image_transport: raw        # raw (sensor_msgs/Image) or compressed (IMAGE_TOPIC/compressed)
    calibration: ""             # a camera calibration file (hrcopt robot calibrate)
    instruction_wait: 5.0       # s before the robot looks whether its instruction is carried out, and between reminders
    recapture: 0.5              # s between two frames of a look at the board
    settle: 1.0                 # s over which the board must be seen the same, exact, before the robot decides on it
    min_frames: 3               # consecutive frames that must show the same board
    record: ""                  # an MCAP file to record the session in (hrcopt robot replay plays it again)
