"""Runs and records without rclpy: the loopback DDS profile, launching the three
nodes as processes (closed_loop), writing and reading bags."""
