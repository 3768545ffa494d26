# tests/support/common/: helpers every module's tests may use (temp folders, matchers, fixtures).
add_library(graspose_test_support STATIC support/common/temp_dir.cpp)
target_include_directories(graspose_test_support PUBLIC ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(graspose_test_support PUBLIC GTest::gtest Eigen3::Eigen)
target_compile_definitions(graspose_test_support PRIVATE
  GRASPOSE_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data")

# tests/support/rigid/: the rigid pipeline's helpers. Rendered boards at known poses
# (rigid_synthetic.h, header only) and the synthetic APE dataset (ape_synthetic.h).
add_library(graspose_rigid_test_support INTERFACE)
target_include_directories(graspose_rigid_test_support INTERFACE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(graspose_rigid_test_support INTERFACE graspose::rigid_board opencv_imgproc)
add_library(graspose_ape_test_support STATIC support/rigid/ape_synthetic.cpp)
target_include_directories(graspose_ape_test_support PUBLIC ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(graspose_ape_test_support PUBLIC graspose::rigid_ape opencv_imgproc)

add_subdirectory(core)
add_subdirectory(geometry)
add_subdirectory(camera)
add_subdirectory(io)
add_subdirectory(sim)
add_subdirectory(learn)
add_subdirectory(rl)
add_subdirectory(rigid)
add_subdirectory(cloth)
add_subdirectory(nbv)
add_subdirectory(configs)
add_subdirectory(apps)

# Nothing tracked may point outside the repository (scripts/check_self_contained.sh).
add_test(NAME SelfContained COMMAND ${PROJECT_SOURCE_DIR}/scripts/check_self_contained.sh)
add_test(NAME LayeredIncludes COMMAND python3 ${PROJECT_SOURCE_DIR}/scripts/check_layers.py)
