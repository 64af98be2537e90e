"""The seed paper's passive forward run as plain numbers, so that the command line's parser shows them
as defaults without importing the simulator (NumPy, SciPy, Pinocchio); `spacetime.walking.simulate` uses them.

Brogan, Granata & Sheth, section 3.1: "initialized with leg angles of +-15 deg, stance leg velocity of
60 deg/sec and swing leg velocity of 0 deg/sec", angles measured from the slope normal. Read as a state
just after a heel strike: the stance leg 15 deg behind the normal (hip behind the stance foot) rotating
forward at 60 deg/s, the trailing swing leg 15 deg the other way, at rest. In this package's coordinates
(stance angle, hip angle = swing minus stance): q = (-15, +30) deg, v = (60, -60) deg/s. The other sign
choice (stance +15 deg, swing -15 deg) puts the swing foot ahead on the slope: that is a pre-impact
state, not a start.
"""

SEED_STEPS = 100
SEED_STANCE_DEG = -15.0  # leg angles from the slope normal
SEED_SWING_DEG = 15.0
SEED_STANCE_RATE_DEG_PER_S = 60.0
SEED_SWING_RATE_DEG_PER_S = 0.0
