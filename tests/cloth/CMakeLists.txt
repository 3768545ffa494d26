# One test executable per unit, folder per room (mirrors src/cloth/<room>/).
graspose_test(NAME cloth_world_test SOURCES world/cloth_world_test.cpp
              DEPS graspose::cloth_world opencv_imgproc)
