"""Running episodes: fields, grids, the episode table, workers and sweeps."""
