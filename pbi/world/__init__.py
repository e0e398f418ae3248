"""Simulated reality: the MuJoCo model of arm, hand, table and objects, scene files, physics,
rendering, and SimRobot, which implements the robot interface on it.
"""
