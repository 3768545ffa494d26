# One test executable per *_test.cpp file; ape_*_test.cpp files test the torch library.
file(GLOB rigid_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
foreach(test_source ${rigid_tests})
  get_filename_component(unit ${test_source} NAME_WE)
  if(unit MATCHES "^ape_")
    graspose_test(NAME rigid_${unit} SOURCES ${test_source} DEPS graspose::rigid_ape graspose_ape_test_support)
  else()
    graspose_test(NAME rigid_${unit} SOURCES ${test_source}
                  DEPS graspose::rigid opencv_aruco opencv_calib3d)
  endif()
endforeach()
