# The simulated capture session (graspose sim-capture): built-in objects, the session's
# config, the MuJoCo scene and the exact ground truth.
graspose_module(NAME rigid_sim
  SOURCES sim_objects.cpp sim_config.cpp sim_scene.cpp sim_capture.cpp
  PUBLIC_DEPS graspose::rigid_board graspose::rigid_object graspose::rigid_eval graspose::sim
              graspose::core graspose::geometry graspose::camera graspose::io Eigen3::Eigen
              opencv_core
  PRIVATE_DEPS opencv_imgproc)
