cmake_minimum_required(VERSION 3.21)
project(nao_foql_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(nav_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/ObstacleAlert.msg"
  "msg/LearningStats.msg"
  "msg/Landmark.msg"
  "msg/LandmarkArray.msg"
  "msg/TrackingError.msg"
  "msg/SimStatus.msg"
  "msg/GoalStatus.msg"
  "msg/SafetyStatus.msg"
  "msg/Yield.msg"
  "srv/PlanPath.srv"
  DEPENDENCIES std_msgs geometry_msgs nav_msgs
)

# The PyPI ros-jazzy-* wheels export their *__rosidl_generator_py targets with
# include directories of the machine that built them (/opt/python/...), and
# CMake stops at generate time on a path that does not exist. Our own
# generator_py target gets the right Python and NumPy include directories
# anyway, so keep only the directories that exist; a stock ROS install is
# left as it is.
foreach(dep std_msgs geometry_msgs nav_msgs builtin_interfaces service_msgs)
  set(target ${dep}::${dep}__rosidl_generator_py)
  if(TARGET ${target})
    get_target_property(dirs ${target} INTERFACE_INCLUDE_DIRECTORIES)
    set(existing "")
    foreach(dir IN LISTS dirs)
      if(dir MATCHES "^\\$<" OR EXISTS "${dir}")
        list(APPEND existing "${dir}")
      endif()
    endforeach()
    set_property(TARGET ${target} PROPERTY INTERFACE_INCLUDE_DIRECTORIES "${existing}")
  endif()
endforeach()

ament_export_dependencies(rosidl_default_runtime)
ament_package()
