graspose_module(NAME io
  SOURCES atomic_file.cpp bop_dataset.cpp bop_results.cpp camera_file.cpp filmstrip.cpp frame_source.cpp image_io.cpp
          json_config.cpp ply.cpp pose_json.cpp run_folder.cpp
  PUBLIC_DEPS graspose::core graspose::geometry graspose::camera Eigen3::Eigen
              nlohmann_json::nlohmann_json opencv_core opencv_imgproc opencv_imgcodecs
              opencv_videoio)
