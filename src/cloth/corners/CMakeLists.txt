# Lateral corner types from classified depth edges (thesis 4.2.2): depth only, runs on real
# images.
graspose_module(NAME cloth_corners
  SOURCES corner_types.cpp
  PUBLIC_DEPS graspose::core opencv_core
  PRIVATE_DEPS opencv_imgproc)
