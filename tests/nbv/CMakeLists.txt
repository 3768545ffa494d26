# One test executable per room (mirrors src/nbv/<room>/).
graspose_test(NAME nbv_world_test SOURCES world/arm_world_test.cpp DEPS graspose::nbv_world)
