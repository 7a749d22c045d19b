"""The optimizer's defaults, one home for each: the library's functions and the command
line's options both take them from here. Importing this module loads nothing else, so the
CLI can show them in its help without loading CasADi's solvers."""

MESH = 50  # collocation intervals of the gait (Radau degree 3: 22 ms intervals at 1.12 s)
CHECK_MESH = 100  # the mesh check's intervals
# the start: a cycle of the controller's walk, that cycle perturbed, or the human data's angles
GUESSES = ("walk", "perturbed", "data")
MAX_ITER = 1000  # Ipopt's iteration limit of each stage
PRINT_EVERY = 10  # Ipopt prints one iteration line in this many
GUESS_CYCLE = 4  # the walk's cycle taken as the guess, from 0: the first ones still settle
# candidates the controller search (--robust) simulates: the shipped robust controller's
# budget (from the baseline, the search's best recovers from the paper's +150 N in 3.4 s
# with held torques after 1,000, in 1.7 s after 2,500, and barely changes after that)
EVALUATIONS = 2500
SEED = 1  # the controller search's random seed
