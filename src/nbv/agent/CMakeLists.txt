# The next-best-view agent: the task as an rl::Env (the world, the estimator and the state's
# encoder, the reward per step), episodes of every policy and the scores of Table 5.1.
graspose_module(NAME nbv_agent
  SOURCES nbv_env.cpp nbv_episode.cpp
  PUBLIC_DEPS graspose::nbv_estimator graspose::nbv_policy graspose::nbv_reward
              graspose::nbv_world graspose::rl graspose::rl_base graspose::core Eigen3::Eigen
              opencv_core)
