"""The names of the indices a workspace map can carry (:func:`~stewart_dnn.analysis.workspace`).

Imports nothing: the command line offers them as choices without loading the analyses.
"""

# the first five from the (scaled) Jacobian's singular values, the last three from the
# speed-capability zonotope
KINEMATIC_INDICES = ("condition", "lci", "sigma_min", "sigma_max", "manipulability")
SPEED_INDICES = ("speed", "speed_held", "speed_gain")
INDEX_NAMES = KINEMATIC_INDICES + SPEED_INDICES
