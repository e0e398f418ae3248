"""Stereo perception: keypoint models of the objects, identification and 3-D localisation from one
stereo pair.
"""
