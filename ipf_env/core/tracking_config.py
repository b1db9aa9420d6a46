"""Options of the COMAN tracking controllers (``tracking`` of a scenario or an env): the
whole-body tracking and IK (:class:`TrackingConfig`) and the whole-body QP (:class:`WBCConfig`,
``tracking.wbc``). Plain pydantic models: importing them loads neither MuJoCo nor Numba."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

__all__ = ["SERVO_PHYSICS_TIMESTEP", "WBC_PHYSICS_TIMESTEP", "TrackingConfig", "WBCConfig"]

#: MuJoCo's physics step under the position servos, s: the timestep written into the shipped MJCF
#: (``assets/derive_mjcf.py``); stiff servos need it.
SERVO_PHYSICS_TIMESTEP = 0.002
#: MuJoCo's physics step under the whole-body QP, s (the QP itself solves every ``wbc.period``).
WBC_PHYSICS_TIMESTEP = 0.005


class WBCConfig(BaseModel):
    """Gains and task weights of the whole-body QP (``tracking.wbc``). Gains: kp in 1/s^2, kd in 1/s."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    kp_com: float = Field(100.0, ge=0.0, description="CoM position gain of the centroidal force task, 1/s^2")
    kd_com: float = Field(20.0, ge=0.0, description="CoM velocity gain of the centroidal force task, 1/s")
    kp_torso: float = Field(400.0, ge=0.0, description="torso roll/pitch (the flywheel) angle gain, 1/s^2")
    kd_torso: float = Field(40.0, ge=0.0, description="torso roll/pitch rate gain, 1/s")
    kp_level: float = Field(400.0, ge=0.0, description="pelvis and feet orientation gain, 1/s^2")
    kd_level: float = Field(40.0, ge=0.0, description="pelvis and feet angular rate gain, 1/s")
    kp_swing: float = Field(2500.0, ge=0.0, description="swing ankle position gain, 1/s^2")
    kd_swing: float = Field(100.0, ge=0.0, description="swing ankle velocity gain, 1/s")
    kp_posture: float = Field(100.0, ge=0.0, description="joint posture gain, 1/s^2")
    kd_posture: float = Field(20.0, ge=0.0, description="joint posture rate gain, 1/s")
    w_force: float = Field(0.1, ge=0.0, description="weight of the centroidal force task, per N^2")
    w_cop: float = Field(1.0, ge=0.0, description="box feet: weight of the CoP task (moment of the contact forces "
                                                  "about the planned CoP), per (N m)^2")
    w_torso: float = Field(1.0, ge=0.0, description="weight of the torso orientation task")
    w_pelvis: float = Field(0.3, ge=0.0, description="weight of the level-pelvis task")
    w_swing: float = Field(10.0, ge=0.0, description="weight of the swing ankle task")
    w_feet_level: float = Field(1.0, ge=0.0, description="weight of the level swing foot task")
    w_posture: float = Field(0.01, ge=0.0, description="weight of legs and waist toward the IK solution")
    w_arms: float = Field(0.3, ge=0.0, description="weight of the arms toward the home posture (they must not swing up)")
    regularization: float = Field(1e-6, gt=0.0, description="Tikhonov term on joint accelerations and forces")
    friction: float = Field(0.7, gt=0.0, le=2.0, description="friction pyramid coefficient")
    min_normal_force: float = Field(5.0, ge=0.0, description="least normal force of the stance foot, N")
    joint_limit_horizon: float = Field(
        0.1, ge=0.0, description="s; the joint accelerations keep every actuated joint inside its range over this "
                                 "horizon (a joint at its stop takes a constraint force the QP does not model); 0: off")
    period: float | None = Field(
        0.01, gt=0.0, le=0.02, description="s between two QP solves (joint-level feedback about the QP's predicted "
                                           "motion in between; also a solve at each touchdown); None: every physics step")
    joint_feedback: float = Field(
        0.3, ge=0.0, le=2.0, description="gains of that feedback, times the model's servo gains (0: torques held)")
    damping_compensation: float = Field(
        1.0, ge=0.0, le=1.0, description="fraction of the model's passive joint forces (its joint damping) the QP's "
                                         "dynamics cancel; 1: all (a robot whose damping is less than the model's "
                                         "is then driven with negative damping), 0: none, as TSID and IHMC's "
                                         "inverse dynamics, which leave the damping to dissipate")
    edge_contact: Literal["hold", "roll", "partial"] = Field(
        "hold", description="box feet: a contact foot on an edge (its sole tilted beyond edge_tilt): hold: held at "
                            "its tilt; roll: rolled flat about its corners within edge_tolerance of the lowest; "
                            "partial: rolled, and only those corners carry force (ipf_env.coman.edge_contact)")
    edge_tilt: float = Field(0.03, gt=0.0, le=0.5, description="edge_contact: sole tilt (the normal's larger "
                                                               "horizontal component) beyond which a foot is on an edge")
    edge_tolerance: float = Field(0.003, gt=0.0, le=0.05, description="edge_contact: m above the lowest corner "
                                                                      "within which a corner touches")
    lifted_stance: Literal["level", "pose"] = Field(
        "level", description="box feet, contacts: measured: a stance foot out of contact (a bounce): level: its sole "
                             "kept level; pose: its ankle also driven back to where it landed (the swing task's "
                             "gains and weight)")
    solver: str = Field("daqp", description="qpsolvers backend")
    contacts: Literal["stance", "measured"] = Field(
        "measured", description="stance: the scheduled stance foot is the one contact; measured: the feet that "
                                "touch the ground now (double support, early or late touchdowns, flight)")


class TrackingConfig(BaseModel):
    """Options of the robot's tracking of the NMPC plan (``tracking``). Fields that default to None
    are resolved by ``controller`` (see each field)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    controller: Literal["servo", "wbc"] = Field(
        "wbc", description="wbc: the torque-level whole-body QP (ipf_env.coman.wbc); servo: the IK joint targets to "
                           "MuJoCo's position servos")
    wbc: WBCConfig = Field(default_factory=WBCConfig, description="gains and weights of the whole-body QP")
    physics_timestep: float | None = Field(
        None, gt=0.0, le=0.01,
        description="MuJoCo's physics step, s; None: WBC_PHYSICS_TIMESTEP (0.005) for wbc, SERVO_PHYSICS_TIMESTEP "
                    "(0.002, the MJCF's) for servo. Every period (replan, IK, wbc.period, step duration, weight "
                    "shift) must be a whole number of it")
    ik_period: float = Field(0.01, gt=0.0, le=0.05, description="IK update period, s (joint targets interpolated between)")
    lift: float = Field(0.05, ge=0.0, le=0.2, description="swing foot lift above the higher support, m")
    hold_fraction: float = Field(0.2, ge=0.0, lt=0.8, description="fraction of the step before the swing foot lifts")
    settle_fraction: float | None = Field(
        None, ge=0.0, lt=0.5,
        description="fraction of the swing with the foot over its target; None: 0.1 for wbc, 0.2 for servo")
    swing_land_fraction: float = Field(
        1.0, gt=0.5, le=1.0, description="the swing foot reaches the ground at this fraction of the swing")
    touchdown_depth: float = Field(
        0.002, ge=0.0, le=0.02, description="landing: clock: landing target below the terrain, m (ensures contact)")
    landing: Literal["clock", "contact"] = Field(
        "clock", description="clock: a phase-based swing reference, the step ends when the clock says and the support "
                             "is the foot where it is then; contact: the swing re-planned every IK period "
                             "(ipf_env.coman.swing) with its velocity and acceleration fed to the whole-body QP, "
                             "the step ends on the swing foot's contact, the NMPC's clock follows the touchdown and "
                             "its support is the stance sole where it is")
    min_swing_fraction: float = Field(
        0.5, ge=0.0, le=1.0, description="landing: contact: a contact ends the step once this much of the swing passed")
    max_lateness: float = Field(
        0.05, ge=0.0, le=0.5, description="landing: contact: s a step waits past its planned end for contact")
    freeze_fraction: float = Field(
        0.8, ge=0.0, le=1.0, description="landing: contact: the swing follows the plan's foothold until this "
                                         "fraction of the swing, then keeps it")
    touchdown_velocity: float = Field(
        0.3, ge=0.0, le=1.0, description="landing: contact: downward ankle velocity at the ground, m/s; the "
                                          "reference keeps descending at it until contact")
    land_early: float = Field(
        0.02, ge=0.0, le=0.1, description="landing: contact: the ankle reaches the ground this long before the "
                                          "step's planned end, s")
    max_depth: float = Field(
        0.02, ge=0.0, le=0.05, description="landing: contact: how far below the ground the reference descends, m")
    swing_max_acceleration: float = Field(
        30.0, gt=0.0, le=500.0, description="landing: contact: m/s^2 a re-planned move may peak at: a late re-timing or "
                                            "foothold change lands later rather than faster")
    descent_max_acceleration: float | None = Field(
        None, gt=0.0, le=1000.0, description="landing: contact: m/s^2 a foothold move during the descent may peak "
                                             "at (the x, y arrival may pass the landing time); None: it arrives by "
                                             "the landing time, however fast")
    leg_momentum: bool = Field(
        False, description="landing: contact: the swing leg's angular momentum rate about the CoM, predicted from "
                           "its swing reference, goes to the NMPC as a CoP offset over its horizon "
                           "(ipf_env.coman.leg_momentum): the CoP bounds hold for the CoP with the leg's reaction")
    weight_shift_duration: float | None = Field(
        None, ge=0.0, le=5.0,
        description="initial double-support weight shift, s (0: start stepping at once); None: 0 for wbc, 1.2 for servo")
    start_moving: bool | None = Field(
        None, description="start the gait with the CoM velocity that puts the DCM on the gait's initial offset "
                          "(as the IPF plants start; point feet cannot shift their weight standing); None: "
                          "True for wbc, False for servo")
    com_height_offset: float = Field(
        0.0, ge=-0.1, le=0.02,
        description="NMPC h_c_ref = CoM height of the home posture + this, m (negative: more knee bend)")
    com_feedback: float = Field(0.0, ge=0.0, le=50.0, description="extra CoM position feedback gain in the IK target, 1/s")
    velocity_lead: bool = Field(True, description="servo set-point lead (kv/kp) qdot_ref: damp the velocity error, not the velocity")
    waist_velocity_lead: bool = Field(True, description="the same lead on the waist joints (the flywheel)")
    state_feedback_gain: float = Field(
        0.3, ge=0.0, le=1.0,
        description="NMPC initial state = prediction + gain (measurement - prediction); 1: the raw measurement")
    angle_feedback_gain: float | None = Field(
        None, ge=0.0, le=1.0, description="observer gain of the body angles (None: state_feedback_gain)")
    innovation_low: float = Field(0.01, ge=0.0, description="DCM innovation below which the gain is state_feedback_gain, m")
    innovation_high: float = Field(0.03, gt=0.0, description="DCM innovation above which the measurement is taken whole, m")
    min_step_duration: float = Field(
        0.3, gt=0.0, le=2.0, description="shortest step the robot's swing can make, s: adaptive step timing "
                                         "(timing.adaptive) shortens steps no further")
    swing_speed: float | None = Field(
        None, gt=0.0, le=10.0, description="m/s the swing foot covers along x and y: with adaptive step timing the "
                                           "NMPC plans the landing point within reach in the remaining time "
                                           "(timing.swing_speed); None: no limit")
    torso_feedback: float = Field(
        0.0, ge=0.0, le=3.0,
        description="stance hip (HipLat, HipSag) set points += this x (measured - planned) torso world roll/pitch, "
                    "rad/rad; for point feet, whose passive ankle leaves the torso's world angle to the stance hip")

    @property
    def landing_phase(self) -> float:
        """Fraction of the step at which the swing foot should be on the ground again."""
        return self.hold_fraction + (1.0 - self.hold_fraction) * self.swing_land_fraction

    @model_validator(mode="after")
    def _resolve_by_controller(self) -> TrackingConfig:
        """Resolve the None fields for the controller: the servos shift the weight for 1.2 s, then
        step, on a 2 ms physics step, the swing foot over its target for the last 20 % of the swing;
        the QP starts stepping at once, moving (as the IPF plants start), on a 5 ms physics step, the
        swing foot settling for the last 10 %."""
        wbc = self.controller == "wbc"
        if self.weight_shift_duration is None:
            object.__setattr__(self, "weight_shift_duration", 0.0 if wbc else 1.2)
        if self.start_moving is None:
            object.__setattr__(self, "start_moving", wbc)
        if self.physics_timestep is None:
            object.__setattr__(self, "physics_timestep", WBC_PHYSICS_TIMESTEP if wbc else SERVO_PHYSICS_TIMESTEP)
        if self.settle_fraction is None:
            object.__setattr__(self, "settle_fraction", 0.1 if wbc else 0.2)
        return self
