"""Workflows over many analyses: the seed's one-at-a-time parametric study."""
