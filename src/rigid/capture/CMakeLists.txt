# Automatic labelling of a filmed session (graspose capture): board pose per frame, label
# masks, frame gates, the coverage map, the progress file that makes a run resumable.
graspose_module(NAME rigid_capture
  SOURCES capture.cpp capture_config.cpp capture_progress.cpp capture_summary.cpp
          coverage_map.cpp frame_gates.cpp frame_labeller.cpp label_masks.cpp
  PUBLIC_DEPS graspose::rigid_board graspose::rigid_object graspose::core graspose::geometry
              graspose::camera graspose::io Eigen3::Eigen opencv_core
  PRIVATE_DEPS opencv_calib3d opencv_imgproc)
