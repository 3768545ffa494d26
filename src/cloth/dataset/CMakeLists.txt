# Filming datasets of the simulated cloth: turns, regrasps, sensor depth, labels.
graspose_module(NAME cloth_dataset
  SOURCES cloth_dataset.cpp
  PUBLIC_DEPS graspose::cloth_world graspose::cloth_labels graspose::cloth_edges graspose::io
              graspose::core
  PRIVATE_DEPS opencv_imgproc)
