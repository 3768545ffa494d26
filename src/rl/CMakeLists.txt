# Reinforcement learning (thesis ch. 5): the Env interface, Pendulum (the learner's check), the
# replay buffer and Soft Actor-Critic. Like learn, two libraries: rl_base is torch-free (envs,
# buffer, configs) so that environment tests start without libtorch; rl adds the learner.
graspose_module(NAME rl_base
  SOURCES env.cpp pendulum.cpp replay_buffer.cpp sac_config.cpp
  PUBLIC_DEPS graspose::core graspose::io nlohmann_json::nlohmann_json)
graspose_module(NAME rl
  SOURCES sac.cpp sac_trainer.cpp
  PUBLIC_DEPS graspose::rl_base graspose::learn)
