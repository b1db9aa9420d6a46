"""The MuJoCo COMAN humanoid (paper Sec. IV-B): model and assets, leg IK, whole-body tracking
(position servos or the torque-level whole-body QP), the closed loop, videos."""

__all__ = ["model", "ik", "tracking", "wbc", "simulation", "video"]
