# One test executable per unit.
foreach(unit atomic_file bop_dataset bop_results camera_file config_archive frame_source image_io json_config ply pose_json
        run_folder)
  graspose_test(NAME io_${unit}_test SOURCES ${unit}_test.cpp DEPS graspose::io)
endforeach()
