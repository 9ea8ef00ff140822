"""Numerical building blocks with no model in them: bracketed roots and bounded minima over many
problems at once, interval measures, circle fits."""
