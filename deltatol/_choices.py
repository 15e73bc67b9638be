"""Choices the command line offers, kept free of numpy so ``deltatol --help`` starts fast.

``deltatol.tolerance.spec.DISTRIBUTIONS`` and ``deltatol.tolerance.variants.MODES`` are these tuples.
"""

#: the distributions a tolerance can have
DISTRIBUTIONS = ("uniform", "normal", "truncnormal")
#: the ways ``deltatol variants`` draws deviations
MODES = ("sweep", "corners", "monte-carlo", "sobol")
#: the studies ``deltatol study`` runs (``deltatol.folders.runner``)
STUDIES = ("delta-tolerance", "serial-links", "calibration", "sensitivity")
#: the robots a study can take: serial-links an arm, sensitivity a Delta
STUDY_ROBOTS = ("abb_irb2600", "kuka_kr6", "delta_revolute", "delta_prismatic")
