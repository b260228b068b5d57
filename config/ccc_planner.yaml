# Default parameters of ccc_planner_node (`make run`, or
#   ros2 run ccc_planner ccc_planner_node --ros-args --params-file config/ccc_planner.yaml
#   ros2 launch ccc_planner ccc_planner.launch.py).
# "/**" applies them whatever the node is named or remapped to. A key naming one node must be the
# node's name, `ccc_planner` (or `/<namespace>/ccc_planner`), not the executable's `ccc_planner_node`;
# the node warns at start-up about keys that reach no node here and about unknown parameter names.
# The doubles accept integers (2 is read as 2.0).
# The values are the node's own defaults (ccc_planner/ros/parameters.py PARAMETERS).
/**:
  ros__parameters:
    # minimum turning radius r_min of the vehicle [m] (> 0)
    minimum_turning_radius: 1.0
    # arc-length step between the poses of the published nav_msgs/Path [m] (> 0)
    path_resolution: 0.05
    # frame every input must be in; "" = start and goal only have to agree (nothing is transformed)
    global_frame: ""
    # which CCC path of the desired length to pick: "paper", "smoothest" or "continuous" (the paper's
    # continuous deformation: the path varies continuously with the length)
    objective: "paper"
    # on a failed topic-driven plan, publish an empty Path and a lone DELETEALL marker
    clear_on_failure: true
    # constant vehicle speed [m/s] (> 0): length = speed x desired arrival time; Path pose stamps
    speed: 1.0
    # lifecycle: configure and activate at start-up (false: wait for a lifecycle manager / `ros2 lifecycle set`)
    autostart: true
    # where the start pose comes from: "topic" (start_pose / initialpose) or "odometry" (the latest `odom` pose)
    start_source: "topic"
    # following a deadline (arrival_deadline in odometry mode, the ~/arrive action); the values are the
    # arrival controller's defaults (ccc_planner/arrival.py ArrivalSettings):
    # at most one replan check per period [s of ROS time] (> 0)
    replan_period: 0.2
    # replan when the vehicle is farther than this from where the time-stamped plan says it should be [m] (> 0)
    replan_distance: 0.05
    # replan when the vehicle is ahead of or behind the plan's schedule by more than this [s] (> 0)
    replan_time_tolerance: 0.01
    # arrived: within this distance [m] and heading difference [rad] of the goal (> 0)
    goal_tolerance: 0.05
    goal_heading_tolerance: 0.05
    # give up (DEADLINE_MISSED) this long after the later of the deadline and the arrival predicted then,
    # without arriving [s] (> 0)
    arrival_grace_time: 5.0
    # largest rate of the ~/arrive action's feedback [Hz] (> 0)
    feedback_rate: 10.0
    # an ~/arrive goal waits this long for a first odometry before it ends with NO_ODOMETRY [s, steady clock] (> 0)
    odometry_timeout: 1.0
