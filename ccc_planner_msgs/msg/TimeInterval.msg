# A closed interval [lower, upper] of times [s], relative to a departure time.
# upper = +inf (float64 infinity) means the interval is unbounded above; lower == upper is a single time.

# Start of the interval [s].
float64 lower
# End of the interval [s]; +inf when unbounded.
float64 upper
