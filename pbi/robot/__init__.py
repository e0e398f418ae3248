"""The robot interface: what a real robot driver implements (arm position commands at 100 Hz, hand
velocity commands at about 10 Hz, joint, tactile and stereo readings, a clock), and the data it
exchanges.
"""
