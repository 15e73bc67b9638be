"""The analysis engine: a robot, tolerances and a workspace in; worst cases, probabilities and
contributions out."""
