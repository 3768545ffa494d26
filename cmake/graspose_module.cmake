# Helpers that keep every module's CMakeLists short and alike.

set(GRASPOSE_WARNINGS -Wall -Wextra -Wpedantic -Wno-unused-parameter)

# graspose_module(NAME <module> SOURCES <cpp...> [PUBLIC_DEPS <targets...>] [PRIVATE_DEPS ...])
# Defines the static library graspose_<module> (alias graspose::<module>) whose public headers
# live under include/graspose/<module>/.
function(graspose_module)
  cmake_parse_arguments(ARG "" "NAME" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  set(target graspose_${ARG_NAME})
  if(NOT ARG_SOURCES)
    # A module whose first source has not landed yet: headers only, so the tree still configures.
    message(WARNING "module ${ARG_NAME} has no sources yet; building it as headers only")
    add_library(${target} INTERFACE)
    add_library(graspose::${ARG_NAME} ALIAS ${target})
    target_include_directories(${target} INTERFACE ${PROJECT_SOURCE_DIR}/include)
    target_link_libraries(${target} INTERFACE ${ARG_PUBLIC_DEPS})
    return()
  endif()
  add_library(${target} STATIC ${ARG_SOURCES})
  add_library(graspose::${ARG_NAME} ALIAS ${target})
  target_include_directories(${target} PUBLIC ${PROJECT_SOURCE_DIR}/include
                                       PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${target} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  target_compile_options(${target} PRIVATE ${GRASPOSE_WARNINGS})
  if(GRASPOSE_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
  set_target_properties(${target} PROPERTIES POSITION_INDEPENDENT_CODE ON)
endfunction()

# graspose_test(NAME <name> SOURCES <cpp...> DEPS <targets...>)
# One GoogleTest executable registered with CTest test by test.
function(graspose_test)
  cmake_parse_arguments(ARG "" "NAME" "SOURCES;DEPS" ${ARGN})
  add_executable(${ARG_NAME} ${ARG_SOURCES})
  target_link_libraries(${ARG_NAME} PRIVATE ${ARG_DEPS} graspose_test_support GTest::gmock
                                            GTest::gtest_main)
  target_compile_options(${ARG_NAME} PRIVATE ${GRASPOSE_WARNINGS})
  target_compile_definitions(${ARG_NAME} PRIVATE
    GRASPOSE_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data"
    GRASPOSE_BINARY_DIR="${PROJECT_BINARY_DIR}")
  gtest_discover_tests(${ARG_NAME} DISCOVERY_TIMEOUT 60 TEST_PREFIX "${ARG_NAME}."
                       PROPERTIES ENVIRONMENT "GRASPOSE_LOG_LEVEL=warning")
endfunction()
