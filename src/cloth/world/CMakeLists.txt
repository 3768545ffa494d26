# The simulated hanging cloth: the cloth, its texture, two grippers, the RGB-D camera.
graspose_module(NAME cloth_world
  SOURCES cloth_world.cpp cloth_texture.cpp depth_sensor.cpp
  PUBLIC_DEPS graspose::sim graspose::core graspose::geometry graspose::camera graspose::io
              Eigen3::Eigen opencv_core
  PRIVATE_DEPS opencv_imgproc)
