file(GLOB camera_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
graspose_module(NAME camera
  SOURCES ${camera_sources}
  PUBLIC_DEPS graspose::core Eigen3::Eigen opencv_core)
