"""Inverse kinematics: closed-form UR5 (vectorised) and damped least squares (Pinocchio)."""
