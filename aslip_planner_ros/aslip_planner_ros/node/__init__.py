"""The ROS 2 nodes and what only they use: the planner, simulator and recorder
nodes, message conversion, parameters, QoS, spinning, the lifecycle client, and the
planner's solver process (worker)."""
