foreach(unit error log progress random process statistics format thread_pool enum_names)
  graspose_test(NAME core_${unit}_test SOURCES ${unit}_test.cpp DEPS graspose::core)
endforeach()
