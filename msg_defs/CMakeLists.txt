cmake_minimum_required(VERSION 3.16)
project(nlg_msgs)

# Interface package of nlg-sim: the messages exchanged by the runway, gear-dynamics,
# speed-ramp and recorder nodes.  Add new .msg files to NLG_MSG_FILES, .srv files to
# NLG_SRV_FILES below.
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)

set(NLG_MSG_FILES
  "msg/GearState.msg"
  "msg/RunwayExcitation.msg"
  "msg/SteeringTorque.msg"
  "msg/SpeedCommand.msg"
  "msg/RunStart.msg"
)
set(NLG_SRV_FILES
  "srv/ResetTo.srv"
)

rosidl_generate_interfaces(${PROJECT_NAME}
  ${NLG_MSG_FILES}
  ${NLG_SRV_FILES}
  DEPENDENCIES std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
