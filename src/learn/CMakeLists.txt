# libtorch building blocks, in two static libraries:
#  - graspose::learn_base: the torch-free part (configs, data loader, metrics log, schedules,
#    early stopping). Code and tests that need only these do not link libtorch, whose 280
#    shared libraries cost ~0.7 s at every process start (each ctest test is a process).
#  - graspose::learn: everything (links learn_base and libtorch). Link this one.
#
# Debian's libtorch-dev ships TorchConfig.cmake: TORCH_LIBRARIES is
# "torch;torch_library;libc10.so"; the torch target adds the include folders /usr/include and
# /usr/include/torch/csrc/api/include (as system includes), the definitions USE_DISTRIBUTED
# USE_C10D_GLOO USE_RPC USE_TENSORPIPE and -D_GLIBCXX_USE_CXX11_ABI=1 (GCC's default anyway).
# Only this module finds Torch; its targets reach users through graspose::learn.
find_package(Torch REQUIRED)
# Torch's imported targets are local to this folder, but their interface properties name each
# other ($<TARGET_PROPERTY:torch_cpu,...>, protobuf::libprotobuf, glog::glog) and are evaluated
# in every consumer's folder (tests/learn, later the pipelines): make them global.
get_property(learn_torch_targets DIRECTORY PROPERTY IMPORTED_TARGETS)
set_target_properties(${learn_torch_targets} PROPERTIES IMPORTED_GLOBAL TRUE)

# Listed, not globbed: each source must land in the right library. Keep the torch units few,
# as each costs ~10 s and ~1 GB to compile.
graspose_module(NAME learn_base
  SOURCES data_loader.cpp metrics_log.cpp network_config.cpp trainer.cpp
  PUBLIC_DEPS graspose::core graspose::io nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE_DEPS opencv_core opencv_imgproc)
graspose_module(NAME learn
  SOURCES checkpoint.cpp heatmap.cpp hourglass.cpp resnet.cpp rotation_layers.cpp
          torch_setup.cpp training_loop.cpp image_tensor.cpp distributed.cpp
  PUBLIC_DEPS graspose::learn_base ${TORCH_LIBRARIES} opencv_core)
