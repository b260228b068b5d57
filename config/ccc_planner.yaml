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
    # which CCC path of the desired length to pick: "paper" or "smoothest"
    objective: "paper"
    # on a failed topic-driven plan, publish an empty Path and a lone DELETEALL marker
    clear_on_failure: true
    # constant vehicle speed [m/s] (> 0): length = speed x desired arrival time; Path pose stamps
    speed: 1.0
