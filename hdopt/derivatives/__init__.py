"""Exact first derivatives: CasADi graphs of the closed forms (`symbolic`) and the implicit-function
sensitivities of the engine's roots, extrema and fits, per design and batched."""
