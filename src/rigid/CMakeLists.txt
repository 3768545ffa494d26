# The rigid-object pipeline, in two static libraries:
#  - graspose::rigid: marker boards, capture labelling, blending, simulated sessions, pose
#    evaluation and overlays; free of torch, so its many tests start without loading libtorch.
#  - graspose::rigid_ape: the APE pose network (ape_*.cpp: networks, training data, training,
#    estimation), which needs graspose::learn and libtorch.
file(GLOB rigid_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
file(GLOB rigid_ape_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/ape_*.cpp)
list(REMOVE_ITEM rigid_sources ${rigid_ape_sources})
graspose_module(NAME rigid
  SOURCES ${rigid_sources}
  PUBLIC_DEPS graspose::core graspose::geometry graspose::camera graspose::io graspose::sim
              graspose::learn_base Eigen3::Eigen
              opencv_core opencv_imgproc
  PRIVATE_DEPS opencv_aruco opencv_calib3d opencv_photo)
graspose_module(NAME rigid_ape
  SOURCES ${rigid_ape_sources}
  PUBLIC_DEPS graspose::rigid graspose::learn
  PRIVATE_DEPS opencv_imgcodecs)
