# Physical-edge labels: colour segmentation of the painted hem, and the simulator's exact ones.
graspose_module(NAME cloth_labels
  SOURCES hem_labels.cpp
  PUBLIC_DEPS graspose::camera graspose::geometry graspose::core Eigen3::Eigen opencv_core
  PRIVATE_DEPS opencv_imgproc)
