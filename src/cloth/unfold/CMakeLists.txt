# Unfolding in closed loop (thesis 4.2.5-4.2.6): the simulator's truth about corners and spread,
# the planner and its actions in the cloth world, and the evaluation of Tables 4.3-4.4.
graspose_module(NAME cloth_unfold
  SOURCES cloth_state.cpp unfold_episode.cpp unfold_run.cpp
  PUBLIC_DEPS graspose::cloth_corners graspose::cloth_edges graspose::cloth_detect graspose::cloth_dataset
              graspose::cloth_world graspose::core opencv_core
  PRIVATE_DEPS graspose::io opencv_imgproc)
