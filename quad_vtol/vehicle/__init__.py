"""The vehicle layer: the MJCF quadrotor built through MjSpec, the eq. 4 mixer and the
kinematics (ZYX Euler angles, quaternions).
"""
