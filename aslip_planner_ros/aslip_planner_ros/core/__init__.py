"""The method, no ROS. At this level: the model and its disturbance cases
(model, gait, cases), the set-point profile (setpoint), the settings and the
options that build them (config, options), request checks and error codes
(requests), the plan and its figures (plan, plotting) and the independent
simulation that tests it (simulate). In folders: the NLP and its solver
object (nlp/), the plan methods (methods/), planning a request (solve/) and
the robot's clock (clock/). solver and library re-export solve.solver and
solve.library at their documented paths."""
