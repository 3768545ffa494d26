# The next-best-view reward (thesis eq. 5.1): the estimator's error over the cube's symmetry,
# the visible surface gained, closeness to the other objects.
graspose_module(NAME nbv_reward
  SOURCES reward.cpp
  PUBLIC_DEPS graspose::nbv_world graspose::sim graspose::camera graspose::geometry graspose::io
              Eigen3::Eigen opencv_core)
