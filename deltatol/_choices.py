"""Choices the command line offers, kept free of numpy so ``deltatol --help`` starts fast.

``deltatol.tolerance.spec.DISTRIBUTIONS`` and ``deltatol.tolerance.variants.MODES`` are these tuples.
"""

#: the distributions a tolerance can have
DISTRIBUTIONS = ("uniform", "normal", "truncnormal")
#: the ways ``deltatol variants`` draws deviations
MODES = ("sweep", "corners", "monte-carlo", "sobol")
