"""Pareto optimisation on pymoo: the run and its store, evaluators (serial, processes, Dask),
gradient refinement, front tools."""
