# Perception from depth: the depth band, its edges V_d (and, next, the local and global
# detectors that classify them).
graspose_module(NAME cloth_edges
  SOURCES depth_edges.cpp
  PUBLIC_DEPS graspose::core opencv_core
  PRIVATE_DEPS opencv_imgproc)
