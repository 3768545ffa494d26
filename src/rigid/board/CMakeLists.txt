# Marker boards (grid and ChArUco), their printing, and the board pose in an image.
graspose_module(NAME rigid_board
  SOURCES board.cpp board_pose.cpp calibration.cpp
  PUBLIC_DEPS graspose::core graspose::geometry graspose::camera graspose::io Eigen3::Eigen
              opencv_core
  PRIVATE_DEPS opencv_aruco opencv_calib3d opencv_imgproc)
