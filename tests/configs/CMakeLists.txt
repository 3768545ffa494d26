# Every config through its JSON reader and writer (one typed test over all of them).
graspose_test(NAME configs_test SOURCES configs_test.cpp
              DEPS graspose::rigid_ape graspose::rigid_capture graspose::rigid_sim
                   graspose::rigid_augment graspose::rigid_board graspose::rigid_object
                   graspose::sim graspose::learn graspose::cloth_dataset graspose::cloth_train graspose::nbv_agent)
