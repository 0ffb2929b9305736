cmake_minimum_required(VERSION 3.8)
project(dpso_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(builtin_interfaces REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/ParticleBest.msg"
  "msg/RelativePositions.msg"
  "msg/IrProximity.msg"
  "msg/LearningStatus.msg"
  "msg/EvaluationRecord.msg"
  "msg/TruePoses.msg"
  "msg/Obstacles.msg"
  "srv/RandomizePose.srv"
  "srv/SetActive.srv"
  "srv/SetObstacles.srv"
  DEPENDENCIES std_msgs builtin_interfaces
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
