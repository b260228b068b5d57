# One circular arc (or straight segment) of a CCC path, expressed in the
# frame of the enclosing CCCTrajectory header.

# Signed turning radius [m]: > 0 turns left (counter-clockwise), < 0 turns
# right (clockwise), 0 means a straight segment (infinite radius).
float64 signed_radius
# Centre of the arc [m] (z = 0). Unused (all zero) for a straight segment.
geometry_msgs/Point center
# Start position [m] and heading [rad, counter-clockwise from +x].
float64 start_x
float64 start_y
float64 start_heading
# End position [m] and heading [rad, counter-clockwise from +x].
float64 end_x
float64 end_y
float64 end_heading
# Unsigned turn angle swept by the arc [rad], >= 0 (0 for a straight segment).
float64 angle
# Arc length of the segment [m].
float64 length
