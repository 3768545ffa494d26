add_library(graspose_test_support STATIC support/temp_dir.cpp)
target_include_directories(graspose_test_support PUBLIC ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(graspose_test_support PUBLIC GTest::gtest Eigen3::Eigen)
target_compile_definitions(graspose_test_support PRIVATE
  GRASPOSE_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data")

# The synthetic APE dataset (tests/support/ape_synthetic.h), for the tests that link rigid_ape.
add_library(graspose_ape_test_support STATIC support/ape_synthetic.cpp)
target_include_directories(graspose_ape_test_support PUBLIC ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(graspose_ape_test_support PUBLIC graspose::rigid_ape opencv_imgproc)

add_subdirectory(core)
add_subdirectory(geometry)
add_subdirectory(camera)
add_subdirectory(io)
add_subdirectory(sim)
add_subdirectory(learn)
add_subdirectory(rigid)
add_subdirectory(apps)

# Nothing tracked may point outside the repository (scripts/check_self_contained.sh).
add_test(NAME SelfContained COMMAND ${PROJECT_SOURCE_DIR}/scripts/check_self_contained.sh)
