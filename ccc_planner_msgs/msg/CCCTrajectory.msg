# A curvature-bounded path made of three tangent circular arcs (CCC) between
# two oriented points, as planned by ccc_planner.

# Stamp and frame in which all positions below are expressed.
std_msgs/Header header
# Path word, one letter per segment: L (left arc), R (right arc), S (straight),
# e.g. "LRL" or "RSL".
string word
# Total path length actually achieved [m].
float64 length
# Length that was asked for [m].
float64 desired_length
# Minimum turning radius bound [m].
float64 r_min
# Signed radii of the first, second and third circle of the CCC family member [m]: > 0 turns left
# (counter-clockwise), < 0 turns right (clockwise); r2 = +inf when the middle piece is a straight
# line (k = +-pi/2). All NaN in the "no plan" message published after a failure (word "", no segments).
float64 r1
float64 r2
float64 r3
# Hyperbola parameter of the middle circle's centre [rad], in [-pi/2, 3*pi/2) (the paper's k);
# NaN where the family is degenerate and in the "no plan" message.
float64 k
# The segments, in travel order.
CCCSegment[] segments
# Points where one segment changes over to the next [m] (z = 0).
geometry_msgs/Point[] changeover_points
