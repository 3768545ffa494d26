# Background blending (graspose augment, Poisson image editing) and the background sources.
graspose_module(NAME rigid_augment
  SOURCES augment.cpp backgrounds.cpp
  PUBLIC_DEPS graspose::core graspose::io Eigen3::Eigen opencv_core opencv_imgproc
  PRIVATE_DEPS opencv_photo)
