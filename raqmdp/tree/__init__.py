"""The numba model and search of the tree: compilation policy (jit), vehicle models,
the road in lanes, cost terms, the step and rollout, and Monte Carlo tree search."""
