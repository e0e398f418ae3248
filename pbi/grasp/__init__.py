"""Tactile-feedback grasping and releasing, and the grab/puton motor routines."""
