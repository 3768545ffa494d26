# The cube's pose estimator: rendered views of the cube (torch-free), and the rotation network
# with its training (libtorch).
graspose_module(NAME nbv_estimator
  SOURCES cube_views.cpp view_training.cpp cube_estimator.cpp view_autoencoder.cpp
  PUBLIC_DEPS graspose::nbv_policy graspose::nbv_reward graspose::nbv_world graspose::learn
              graspose::io Eigen3::Eigen opencv_core
  PRIVATE_DEPS opencv_imgproc)
