# One vehicle of a ~/plan_fleet request (ccc_planner_msgs/srv/PlanFleet).

# Label echoed in the response (ids) and in error messages; "" means the vehicle's index ("0", "1", ...).
# Ids must be distinct within a request (INVALID_INPUT otherwise).
string id
# Start pose (position [m], orientation as a quaternion; only yaw is used). Every start and goal of a
# request must be in one frame (and in the node's global_frame when that is set). The start stamps give
# the common departure time (see PlanFleet.srv): equal for every vehicle, or all 0.
geometry_msgs/PoseStamped start
# Goal pose (its stamp is not used).
geometry_msgs/PoseStamped goal
# Minimum turning radius [m]; exactly 0 means the node's `minimum_turning_radius` parameter;
# a negative, NaN or infinite value is refused (INVALID_INPUT).
float64 r_min
# Constant speed [m/s]; exactly 0 means the node's `speed` parameter; negative, NaN or inf is refused.
float64 speed
# Arrival offset [s]: this vehicle arrives at arrival_time + offset (finite; may be negative).
float64 offset
