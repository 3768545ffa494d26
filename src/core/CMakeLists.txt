graspose_module(NAME core
  SOURCES error.cpp format.cpp log.cpp process.cpp progress.cpp random.cpp statistics.cpp
          thread_pool.cpp
  PUBLIC_DEPS Threads::Threads)
target_compile_definitions(graspose_core PRIVATE GRASPOSE_VERSION="${PROJECT_VERSION}")
