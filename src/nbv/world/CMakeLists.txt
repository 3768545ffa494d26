# The arm world: a UR5-like arm with a wrist RGB-D camera, the red-faced cube, the occluders.
graspose_module(NAME nbv_world
  SOURCES arm_world.cpp
  PUBLIC_DEPS graspose::sim graspose::core graspose::geometry graspose::io Eigen3::Eigen opencv_core)
