# One test executable per unit.
foreach(unit atomic_file bop_dataset camera_file frame_source image_io json_config ply pose_json
        run_folder)
  graspose_test(NAME io_${unit}_test SOURCES ${unit}_test.cpp DEPS graspose::io)
endforeach()
