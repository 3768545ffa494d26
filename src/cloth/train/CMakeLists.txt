# Training and evaluating the edge detectors on cloth datasets (thesis 4.2.4, Table 4.5).
graspose_module(NAME cloth_train
  SOURCES edge_data.cpp edge_train.cpp edge_eval.cpp
  PUBLIC_DEPS graspose::cloth_detect graspose::cloth_dataset graspose::learn graspose::core
  PRIVATE_DEPS graspose::io opencv_imgproc opencv_imgcodecs)
