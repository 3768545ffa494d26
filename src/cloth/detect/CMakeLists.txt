# The two edge detectors (thesis 4.2.4): their inputs (distance-normalised patches and window),
# the networks and losses, and the classifier that fuses them. Depth only: runs on real images.
graspose_module(NAME cloth_detect
  SOURCES edge_input.cpp edge_networks.cpp edge_classifier.cpp
  PUBLIC_DEPS graspose::cloth_edges graspose::learn graspose::camera graspose::core opencv_core
              ${TORCH_LIBRARIES}
  PRIVATE_DEPS graspose::io opencv_imgproc)
