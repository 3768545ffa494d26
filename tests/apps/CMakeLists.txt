graspose_test(NAME apps_cli_test SOURCES cli_test.cpp DEPS graspose::io nlohmann_json::nlohmann_json)
target_compile_definitions(apps_cli_test PRIVATE GRASPOSE_CLI_PATH="$<TARGET_FILE:graspose>")
add_dependencies(apps_cli_test graspose)

# train, predict and eval on the synthetic APE dataset.
graspose_test(NAME apps_cli_ape_test SOURCES rigid/cli_ape_test.cpp
              DEPS graspose_ape_test_support nlohmann_json::nlohmann_json)
target_compile_definitions(apps_cli_ape_test PRIVATE GRASPOSE_CLI_PATH="$<TARGET_FILE:graspose>")
add_dependencies(apps_cli_ape_test graspose)
