# The APE pose network (thesis 4.1): configs, crop geometry, training samples, networks,
# training and estimation. The only rigid room that links libtorch (through graspose::learn).
graspose_module(NAME rigid_ape
  SOURCES ape_config.cpp crop_geometry.cpp ape_data.cpp ape_network.cpp ape_train.cpp ape_estimator.cpp
  PUBLIC_DEPS graspose::rigid_object graspose::rigid_augment graspose::rigid_eval
              graspose::learn
  PRIVATE_DEPS opencv_imgcodecs)
