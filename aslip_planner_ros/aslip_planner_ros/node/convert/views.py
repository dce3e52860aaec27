"""What RViz or Foxglove shows of a plan: a MarkerArray of every case and a
Path of the nominal body, from core.geometry, in SI.

Frame: the request's (its start apex's frame_id; VIEW_FRAME where it named
none), x forward from the start apex, z up from the ground the robot
expects, y = 0: the plan is planar. The apex message carries no position, so
the step is drawn from the frame's origin. Every marker is stamped with the
start apex; each Path pose with the time the body passes there.
"""

from __future__ import annotations

from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Point, PoseStamped
from nav_msgs.msg import Path
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from ...core.geometry import plan_geometry
from ...core.model import Units
from ...core.plan import Plan
from .stamps import ns_to_stamp

VIEW_FRAME = "map"  # where the request named no frame
# Marker namespaces, one per kind of thing drawn (the marker id is the case's index).
BODY, TOUCHDOWN, LIFTOFF, FOOT, LEG, GROUND, GOAL = (
    "body_path",
    "touchdown",
    "liftoff",
    "foot",
    "leg_at_touchdown",
    "ground",
    "goal_apex",
)
NAMESPACES = (BODY, TOUCHDOWN, LIFTOFF, FOOT, LEG, GROUND, GOAL)
LINE_WIDTH = 0.01  # [m]
POINT_SIZE = 0.04  # [m]
GROUND_HALF_WIDTH = 0.15  # [m] of the ground drawn either side of the foot


def view_frame(frame: str) -> str:
    return frame or VIEW_FRAME


def case_color(i: int, n: int) -> ColorRGBA:
    """The nominal case white; the others from blue (the first after it) to
    orange, in the plan's case order."""
    if i == 0:
        return ColorRGBA(r=1.0, g=1.0, b=1.0, a=1.0)
    s = (i - 1) / max(n - 2, 1)
    return ColorRGBA(r=0.2 + 0.8 * s, g=0.4 + 0.2 * s, b=1.0 - 0.8 * s, a=0.9)


def plan_markers(plan: Plan, units: Units, stamp_ns: int, frame: str) -> MarkerArray:
    """DELETEALL (the last plan's markers go, whatever its case count), then
    per case: its body path in flight and stance, the body at touchdown and
    at lift-off, the foot contact, the leg at touchdown, its ground, and the
    goal apex it reaches."""
    stamp, frame = ns_to_stamp(stamp_ns), view_frame(frame)
    out = MarkerArray(markers=[Marker(action=Marker.DELETEALL)])
    cases = plan_geometry(plan)
    l0 = units.leg_length

    def point(x, z) -> Point:
        return Point(x=float(x) * l0, y=0.0, z=float(z) * l0)

    def marker(ns, i, kind, color, points, width) -> Marker:
        m = Marker(ns=ns, id=i, type=kind, action=Marker.ADD, color=color, points=points)
        m.header.stamp, m.header.frame_id = stamp, frame
        m.pose.orientation.w = 1.0
        m.scale.x = m.scale.y = m.scale.z = width
        m.lifetime = Duration()  # 0: until replaced
        m.frame_locked = False
        return m

    for i, g in enumerate(cases):
        color = case_color(i, len(cases))
        path = [point(x, z) for x, z in zip(g.x, g.z)]
        fx, fz = g.foot
        ground = [point(fx - GROUND_HALF_WIDTH / l0, fz), point(fx + GROUND_HALF_WIDTH / l0, fz)]
        leg = [point(*g.touchdown), point(*g.foot)]
        out.markers += [
            marker(BODY, i, Marker.LINE_STRIP, color, path, LINE_WIDTH),
            marker(TOUCHDOWN, i, Marker.SPHERE_LIST, color, [point(*g.touchdown)], POINT_SIZE),
            marker(LIFTOFF, i, Marker.SPHERE_LIST, color, [point(*g.liftoff)], POINT_SIZE),
            marker(FOOT, i, Marker.SPHERE_LIST, color, [point(*g.foot)], POINT_SIZE),
            marker(LEG, i, Marker.LINE_LIST, color, leg, LINE_WIDTH),
            marker(GROUND, i, Marker.LINE_LIST, color, ground, LINE_WIDTH),
            marker(GOAL, i, Marker.SPHERE_LIST, color, [point(*g.apex)], 1.5 * POINT_SIZE),
        ]
    return out


def nominal_path(plan: Plan, units: Units, stamp_ns: int, frame: str) -> Path:
    """The nominal case's body path, each pose stamped with its time (a
    phase's first sample, the instant its last one ended, drawn once)."""
    frame = view_frame(frame)
    g = plan_geometry(plan)[0]
    msg = Path()
    msg.header.stamp, msg.header.frame_id = ns_to_stamp(stamp_ns), frame
    last = None
    for t, x, z in zip(g.time, g.x, g.z):
        if t == last:
            continue
        last = t
        pose = PoseStamped()
        pose.header.stamp = ns_to_stamp(stamp_ns + int(round(units.to_si(t, "time") * 1e9)))
        pose.header.frame_id = frame
        pose.pose.position.x = float(units.to_si(x, "length"))
        pose.pose.position.z = float(units.to_si(z, "length"))
        pose.pose.orientation.w = 1.0
        msg.poses.append(pose)
    return msg
