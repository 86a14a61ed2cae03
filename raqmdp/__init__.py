"""raqmdp: risk-averse behavior planning (RA-QMDP) and its SUMO co-simulation testbed."""

__version__ = "0.1.0"
