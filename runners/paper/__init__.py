"""The paper experiments, the calibration, the studies and the results report."""
