# One test executable per unit.
foreach(unit camera_view demo_world mjcf_text renderer scene_builder studio world)
  graspose_test(NAME sim_${unit}_test SOURCES ${unit}_test.cpp DEPS graspose::sim)
endforeach()
