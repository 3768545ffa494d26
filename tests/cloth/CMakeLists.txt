# One test executable per unit, folder per room (mirrors src/cloth/<room>/).
graspose_test(NAME cloth_world_test SOURCES world/cloth_world_test.cpp
              DEPS graspose::cloth_world graspose::cloth_labels graspose::cloth_edges opencv_imgproc)
graspose_test(NAME cloth_depth_sensor_test SOURCES world/depth_sensor_test.cpp
              DEPS graspose::cloth_world)
graspose_test(NAME cloth_depth_edges_test SOURCES edges/depth_edges_test.cpp
              DEPS graspose::cloth_edges)
graspose_test(NAME cloth_hem_labels_test SOURCES labels/hem_labels_test.cpp
              DEPS graspose::cloth_labels opencv_imgproc)
graspose_test(NAME cloth_dataset_test SOURCES dataset/cloth_dataset_test.cpp
              DEPS graspose::cloth_dataset opencv_imgcodecs opencv_imgproc)
graspose_test(NAME cloth_edge_detect_test SOURCES detect/edge_detect_test.cpp
              DEPS graspose::cloth_detect opencv_imgproc)
graspose_test(NAME cloth_edge_train_test SOURCES train/edge_train_test.cpp
              DEPS graspose::cloth_train opencv_imgproc)
graspose_test(NAME cloth_corner_types_test SOURCES corners/corner_types_test.cpp
              DEPS graspose::cloth_corners opencv_imgproc)
graspose_test(NAME cloth_unfold_episode_test SOURCES unfold/unfold_episode_test.cpp
              DEPS graspose::cloth_unfold opencv_imgproc)
graspose_test(NAME cloth_unfold_run_test SOURCES unfold/unfold_run_test.cpp
              DEPS graspose::cloth_unfold graspose::io)
