"""The optimisation problem: the metric registry turned into objective vectors, constraints and
their Jacobians (`objectives.Objectives`)."""
