# A closed interval [lower, upper] of reachable path lengths [m].
# upper = +inf (float64 infinity) means the interval is unbounded above.

# Lower end of the interval [m].
float64 lower
# Upper end of the interval [m]; +inf when unbounded.
float64 upper
