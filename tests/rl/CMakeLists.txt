# Environment, buffer and config tests link only rl_base (no libtorch at start-up); the
# learner's tests link rl.
graspose_test(NAME rl_base_test SOURCES env_test.cpp replay_buffer_test.cpp
              DEPS graspose::rl_base)
graspose_test(NAME rl_sac_test SOURCES sac_test.cpp sac_trainer_test.cpp DEPS graspose::rl)
