cmake_minimum_required(VERSION 3.16)
project(aslip_planner_interfaces NONE)

# C and C++ are needed by the type support libraries rosidl generates.
enable_language(C CXX)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(trajectory_msgs REQUIRED)
find_package(action_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/ApexState.msg"
  "msg/PlanStatistics.msg"
  "msg/PlanFeedback.msg"
  "msg/StepResult.msg"
  "msg/PreparedStep.msg"
  "msg/SetpointPolicy.msg"
  "srv/PlanStep.srv"
  "action/PlanStep.action"
  DEPENDENCIES builtin_interfaces std_msgs trajectory_msgs action_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
