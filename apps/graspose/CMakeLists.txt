add_executable(graspose
  main.cpp command.cpp
  command_render_demo.cpp command_camera.cpp command_bop_info.cpp
  command_board.cpp command_sim_capture.cpp command_capture.cpp command_augment.cpp
  command_eval_labels.cpp command_train.cpp command_predict.cpp command_eval.cpp
  command_demo.cpp)
target_include_directories(graspose PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(graspose PRIVATE graspose::core graspose::io graspose::sim graspose::rigid graspose::rigid_ape
                                       CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_options(graspose PRIVATE ${GRASPOSE_WARNINGS})
