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
# Radii of the first, second and third arc [m] (unsigned; 0 for a straight segment).
float64 r1
float64 r2
float64 r3
# Dimensionless radius ratio / shape parameter of the CCC family [1].
float64 k
# The segments, in travel order.
CCCSegment[] segments
# Points where one segment changes over to the next [m] (z = 0).
geometry_msgs/Point[] changeover_points
