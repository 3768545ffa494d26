# One test executable per unit, folder per room (mirrors src/rigid/<room>/). The rooms without
# torch start their tests without loading libtorch.
set(rigid_cv opencv_core opencv_imgproc)
graspose_test(NAME rigid_object_test SOURCES object/object_test.cpp DEPS graspose::rigid_object)
graspose_test(NAME rigid_board_test SOURCES board/board_test.cpp
              DEPS graspose::rigid_board graspose_rigid_test_support opencv_aruco ${rigid_cv})
graspose_test(NAME rigid_board_pose_test SOURCES board/board_pose_test.cpp
              DEPS graspose::rigid_board graspose_rigid_test_support opencv_calib3d ${rigid_cv})
graspose_test(NAME rigid_calibration_test SOURCES board/calibration_test.cpp
              DEPS graspose::rigid_board graspose_rigid_test_support opencv_aruco ${rigid_cv})
graspose_test(NAME rigid_label_eval_test SOURCES eval/label_eval_test.cpp DEPS graspose::rigid_eval)
graspose_test(NAME rigid_pose_eval_test SOURCES eval/pose_eval_test.cpp DEPS graspose::rigid_eval)
graspose_test(NAME rigid_pose_overlay_test SOURCES eval/pose_overlay_test.cpp
              DEPS graspose::rigid_eval ${rigid_cv})
graspose_test(NAME rigid_capture_test SOURCES capture/capture_test.cpp
              DEPS graspose::rigid_capture graspose::rigid_sim graspose_rigid_test_support
                   ${rigid_cv})
graspose_test(NAME rigid_augment_test SOURCES augment/augment_test.cpp
              DEPS graspose::rigid_augment ${rigid_cv})
graspose_test(NAME rigid_backgrounds_test SOURCES augment/backgrounds_test.cpp
              DEPS graspose::rigid_augment ${rigid_cv})
graspose_test(NAME rigid_sim_objects_test SOURCES sim/sim_objects_test.cpp
              DEPS graspose::rigid_sim ${rigid_cv})
graspose_test(NAME rigid_sim_capture_test SOURCES sim/sim_capture_test.cpp
              DEPS graspose::rigid_sim ${rigid_cv})
foreach(unit ape_config ape_data ape_network ape_train ape_estimator crop_geometry)
  graspose_test(NAME rigid_${unit}_test SOURCES ape/${unit}_test.cpp
                DEPS graspose::rigid_ape graspose_ape_test_support ${rigid_cv})
endforeach()
