"""Joint names, angle conventions and sampling of the trajectory messages."""

from __future__ import annotations

from dataclasses import dataclass

SETPOINT_JOINT = "leg_setpoint"  # the default joint names (parameters setpoint_joint,
TOUCHDOWN_JOINT = "leg_touchdown_angle"  # touchdown_joint)
# Touchdown angle conventions (parameter touchdown_angle_convention): the
# core's angle is the leg's from the vertical, positive with the foot ahead of
# the body; REP 103's positive rotation about y (x forward, z up) swings the
# foot back, so "rep103" publishes the angle negated.
ANGLE_CONVENTIONS = {"foot_ahead": 1.0, "rep103": -1.0}
# Nondimensional spacing of the published set-point samples, besides every
# break of the acceleration (a spline through positions and velocities then
# carries a piecewise-linear acceleration exactly). Message size is answer
# latency: deserialising a PlanStep response took 4.1 ms with 0.01 and 201
# touchdown samples, 1.9 ms with 0.04 and 101 (the same apex errors over 11
# offsets on 4 wide pairs, replayed from the messages).
SAMPLE_DT = 0.04
# A smoother-than-linear acceleration is carried by linear pieces: sample finer.
SAMPLE_DT_CURVED = 0.002
# Of the interpolated schedule, linear between them: with 101 a replay's apex errors
# moved by up to 3e-6 from the plan's, with 151 by less than 1e-6.
TOUCHDOWN_SAMPLES = 151


@dataclass(frozen=True)
class TrajectoryNames:
    """The joint names of the two published trajectories and the sign of the
    touchdown angle on them (ANGLE_CONVENTIONS)."""

    setpoint_joint: str = SETPOINT_JOINT
    touchdown_joint: str = TOUCHDOWN_JOINT
    angle_convention: str = "foot_ahead"

    def validate(self) -> None:
        joints = {"setpoint_joint": self.setpoint_joint, "touchdown_joint": self.touchdown_joint}
        for field, name in joints.items():
            if not name or name != name.strip():
                raise ValueError(f"{field} must be a name without spaces at its ends, got {name!r}")
        if self.setpoint_joint == self.touchdown_joint:
            raise ValueError(f"the two joints must differ, both are {self.setpoint_joint!r}")
        if self.angle_convention not in ANGLE_CONVENTIONS:
            raise ValueError(
                f"touchdown_angle_convention must be one of {tuple(ANGLE_CONVENTIONS)}, "
                f"got {self.angle_convention!r}"
            )

    @property
    def angle_sign(self) -> float:
        return ANGLE_CONVENTIONS[self.angle_convention]


DEFAULT_NAMES = TrajectoryNames()
