"""What the robot runs on (no ROS, no NLP): terrain profiles, goal schedules,
the wide benchmark sample."""
