"""The rules by which ros2_controllers' joint_trajectory_controller (Jazzy)
accepts a trajectory_msgs/JointTrajectory on its topic, as its documentation
and parameters state them, for checking what the planner publishes without
ros2_control installed:

- joint_names: not empty, no duplicates, each one of the controller's
  `joints`; every one of them unless `allow_partial_joints_goal` (default
  false);
- points: not empty; time_from_start strictly increasing;
- each point: positions for every joint named; velocities and accelerations
  empty or one per joint; efforts empty (position/velocity interfaces);
- the last point at rest unless `allow_nonzero_velocity_at_trajectory_end`
  (default false since ros2_controllers PR 834; compared with a float's
  epsilon, as the controller does);
- a trajectory whose header stamp is not zero must not end before now.
"""

from __future__ import annotations

FLOAT_EPSILON = 1.1920929e-07  # std::numeric_limits<float>::epsilon()


def _seconds(d) -> float:
    return d.sec + 1e-9 * d.nanosec


def rejections(msg, params: dict, now_ns: int) -> list:
    """Why the controller of params (its ros__parameters) would reject msg at
    time now_ns; [] when it takes it."""
    joints = list(params["joints"])
    names = list(msg.joint_names)
    out = []
    if not names:
        return ["no joint names"]
    if len(set(names)) != len(names):
        out.append(f"duplicate joint names {names}")
    for name in names:
        if name not in joints:
            out.append(f"joint {name!r} is not one of the controller's {joints}")
    if not params.get("allow_partial_joints_goal", False) and set(names) != set(joints):
        out.append(f"names {names}, not every joint of {joints}")
    points = list(msg.points)
    if not points:
        return out + ["no points"]
    times = [_seconds(p.time_from_start) for p in points]
    for i in range(1, len(times)):
        if not times[i] > times[i - 1]:
            out.append(f"time of point {i} ({times[i]}) not after point {i - 1}'s")
            break
    n = len(names)
    for i, p in enumerate(points):
        if len(p.positions) != n:
            out.append(f"point {i}: {len(p.positions)} positions for {n} joints")
        for field in ("velocities", "accelerations"):
            if len(getattr(p, field)) not in (0, n):
                out.append(f"point {i}: {len(getattr(p, field))} {field} for {n} joints")
        if len(p.effort):
            out.append(f"point {i}: efforts given")
    if not params.get("allow_nonzero_velocity_at_trajectory_end", False):
        if any(abs(v) > FLOAT_EPSILON for v in points[-1].velocities):
            out.append(f"last point not at rest: {list(points[-1].velocities)}")
    stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
    if stamp and stamp + int(times[-1] * 1e9) < now_ns:
        out.append("ends in the past")
    return out
