graspose_module(NAME sim
  SOURCES camera_view.cpp demo_world.cpp mjcf_text.cpp mujoco_glue.cpp renderer.cpp
          scene_builder.cpp studio.cpp world.cpp
  PUBLIC_DEPS graspose::core graspose::geometry graspose::camera graspose::io Eigen3::Eigen
              opencv_core
  PRIVATE_DEPS mujoco::mujoco OSMesa opencv_imgproc opencv_imgcodecs)
