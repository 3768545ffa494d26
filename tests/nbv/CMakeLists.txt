# One test executable per room (mirrors src/nbv/<room>/).
graspose_test(NAME nbv_world_test SOURCES world/arm_world_test.cpp DEPS graspose::nbv_world)
graspose_test(NAME nbv_reward_test SOURCES reward/reward_test.cpp DEPS graspose::nbv_reward)
graspose_test(NAME nbv_policy_test SOURCES policy/baselines_test.cpp DEPS graspose::nbv_policy)
graspose_test(NAME nbv_estimator_test SOURCES estimator/cube_estimator_test.cpp
              DEPS graspose::nbv_estimator)
graspose_test(NAME nbv_agent_test SOURCES agent/nbv_agent_test.cpp DEPS graspose::nbv_agent)
