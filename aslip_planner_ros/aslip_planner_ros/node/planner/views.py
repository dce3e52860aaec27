"""What the planner publishes for people and controllers to follow an
answered plan beside its set point and touchdown schedule: leg_trajectory
(both joints on one time base, for a joint_trajectory_controller),
plan_markers (every case, for RViz or Foxglove) and plan_path (the nominal
body path), latched like the trajectories."""

from __future__ import annotations

from nav_msgs.msg import Path
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from .. import convert
from ..qos import LATCHED


class Views:
    def _create_view_publishers(self) -> None:
        self._pub_leg = self.create_publisher(JointTrajectory, "leg_trajectory", LATCHED)
        self._pub_markers = self.create_publisher(MarkerArray, "plan_markers", LATCHED)
        self._pub_path = self.create_publisher(Path, "plan_path", LATCHED)

    def _publish_views(self, settings, plan, stamp) -> None:
        """The views of plan, the answer stamped stamp (its start apex), in
        the frame of the request it answered."""
        stamp_ns, units, frame = convert.stamp_to_ns(stamp), settings.units, self._frame
        self._pub_leg.publish(convert.leg_trajectory_message(plan, units, stamp_ns, settings.names))
        if plan.cases:  # a plan rebuilt from messages alone has no cases to draw
            self._pub_markers.publish(convert.plan_markers(plan, units, stamp_ns, frame))
            self._pub_path.publish(convert.nominal_path(plan, units, stamp_ns, frame))
