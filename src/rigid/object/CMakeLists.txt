# The object file: name, dimensions, mesh, symmetries and grasps of a rigid object.
graspose_module(NAME rigid_object
  SOURCES object.cpp
  PUBLIC_DEPS graspose::core graspose::geometry graspose::io Eigen3::Eigen)
