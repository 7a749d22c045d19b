"""The closed loop's run defaults, one home for each: the library's functions and the
command line's options both take them from here. Importing this module loads nothing else,
so the CLI can show them in its help without loading CasADi."""

START_SPEED = 1.44877063  # m/s, the reference implementation's initial forward speed
SINKAGE = 0.015  # m, a start state's lowest contact sphere into the ground (the fit's)
PUSH_START = 1.5  # s, the paper's push onset
PUSH_DURATION = 0.2  # s, the paper's push duration
