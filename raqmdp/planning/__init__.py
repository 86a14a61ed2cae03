"""The belief-level planner: the belief and its samples, RA-QMDP's risk-averse choice,
the risk measures, spending the queries, the baselines' beliefs and the planner registry."""
