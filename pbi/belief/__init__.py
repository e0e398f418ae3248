"""The robot's internal model: its own kinematics and collision geometry plus the perceived
objects; distances and Jacobians for control and trajectory optimisation.
"""
