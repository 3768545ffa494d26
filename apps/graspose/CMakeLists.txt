# The graspose command-line program: the commands shared by every pipeline here, each
# pipeline's commands in a folder of its own (rigid/, cloth/, rl/, nbv/).
add_executable(graspose
  main.cpp command.cpp
  command_render_demo.cpp command_camera.cpp command_bop_info.cpp
  rigid/command_board.cpp rigid/command_calibrate.cpp rigid/command_sim_capture.cpp rigid/command_capture.cpp
  rigid/command_augment.cpp rigid/command_eval_labels.cpp rigid/command_train.cpp
  rigid/command_predict.cpp rigid/command_eval.cpp rigid/command_demo.cpp
  cloth/command_cloth.cpp cloth/command_cloth_edges.cpp cloth/command_cloth_unfold.cpp
  cloth/command_cloth_demo.cpp
  rl/command_rl.cpp nbv/command_nbv.cpp nbv/command_nbv_agent.cpp
  nbv/command_nbv_demo.cpp)
target_include_directories(graspose PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(graspose PRIVATE graspose::core graspose::io graspose::sim
                                       graspose::rigid_board graspose::rigid_capture
                                       graspose::rigid_augment graspose::rigid_sim
                                       graspose::rigid_eval graspose::rigid_ape
                                       graspose::cloth_dataset graspose::cloth_train
                                       graspose::cloth_unfold graspose::rl graspose::nbv_world graspose::nbv_estimator graspose::nbv_agent
                                       CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_options(graspose PRIVATE ${GRASPOSE_WARNINGS})
