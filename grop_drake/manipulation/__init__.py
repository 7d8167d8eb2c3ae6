"""Arm kinematics, inverse kinematics and collision-free arm motions."""
