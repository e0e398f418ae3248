"""Trajectory optimisation by approximate inference control (AICO) and the motion problems built
from task variables.
"""
