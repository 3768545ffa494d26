# The viewpoint policies: the thesis's random and top-down baselines, our orbit, and the
# episode score of Table 5.1.
graspose_module(NAME nbv_policy
  SOURCES baselines.cpp
  PUBLIC_DEPS graspose::nbv_reward graspose::nbv_world graspose::geometry graspose::core
              Eigen3::Eigen)
