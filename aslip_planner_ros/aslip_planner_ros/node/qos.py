"""QoS profiles of every topic the nodes speak (one place, imported by all)."""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

# Plans: the latest one is kept for late joiners (recorders, controllers).
LATCHED = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)
# Apex states, goals and step results: every message matters, none is kept.
STATE_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
DIAGNOSTICS_QOS = QoSProfile(depth=10)
# Simulated body, leg and clock: 200 Hz streams.
STREAM_QOS = QoSProfile(depth=100)
# Requests to the planner: a burst is answered (BUSY or a plan), not dropped.
# The default service queue keeps 10 requests, and requests that arrive while
# the node takes another are lost beyond that (callers then hang).
SERVICE_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
# Lifecycle transition events, which the simulator watches to re-ask a
# planner that restarted.
EVENTS_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
