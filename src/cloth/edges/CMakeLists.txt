# Perception from depth: the depth band and its edges V_d (the detectors that classify them
# are in detect/).
graspose_module(NAME cloth_edges
  SOURCES depth_edges.cpp
  PUBLIC_DEPS graspose::core opencv_core
  PRIVATE_DEPS graspose::io opencv_imgproc)
