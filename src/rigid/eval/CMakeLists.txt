# Scoring: labels against ground truth (eval-labels), poses against ground truth (5cm/5deg,
# ADD(-S), 2D projection, thesis Tables 4.1-4.2), the BOP results CSV, and pose overlays.
graspose_module(NAME rigid_eval
  SOURCES label_eval.cpp pose_eval.cpp pose_overlay.cpp
  PUBLIC_DEPS graspose::rigid_object graspose::core graspose::geometry graspose::camera
              graspose::io Eigen3::Eigen opencv_core
  PRIVATE_DEPS opencv_imgproc)
