"""Relational planning: goals, PRADA and A-PRADA, the UCT and SST baselines, the planner service,
the symbolic simulator and the PPDDL reader.
"""
