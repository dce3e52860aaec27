"""Messages <-> core data: every message the nodes build or read is made here.
SI on the wire, nondimensional in the core.

Frames: an ApexState's height is above the ground the robot expects next, its
speed the forward speed. Time of a plan runs from header.stamp of the apex
state it was planned from.

One module per kind of message; every name is importable from here (convert.X).
"""

from __future__ import annotations

from .apex import apex_from_msg, apex_msg, leg_from_msg  # noqa: F401
from .diagnostics import diagnostics_msg, key_values, status  # noqa: F401
from .names import (  # noqa: F401
    ANGLE_CONVENTIONS,
    DEFAULT_NAMES,
    SAMPLE_DT,
    SAMPLE_DT_CURVED,
    SETPOINT_JOINT,
    TOUCHDOWN_JOINT,
    TOUCHDOWN_SAMPLES,
    TrajectoryNames,
)
from .policy import GAIN_SAMPLES, policy_from_message, policy_message  # noqa: F401
from .service import clock_msg, feedback_msg, plan_request  # noqa: F401
from .stamps import (  # noqa: F401
    APEX_FRAMES,
    STAMP_AHEAD_S,
    HeaderError,
    MessageError,
    check_header,
    duration_to_seconds,
    ns_to_stamp,
    seconds_to_duration,
    stamp_to_ns,
)
from .statistics import (  # noqa: F401
    GAIT_FIELDS,
    PREDICTION_FIELDS,
    STEP_FIELDS,
    mark_source,
    statistics_msg,
    step_result_msg,
)
from .trajectories import (  # noqa: F401
    body_odometry,
    leg_joint_state,
    leg_times,
    leg_trajectory_message,
    plan_from_messages,
    prepared_step_msg,
    setpoint_message,
    setpoint_times,
    touchdown_message,
    touchdown_times,
)
from .views import nominal_path, plan_markers, view_frame  # noqa: F401
