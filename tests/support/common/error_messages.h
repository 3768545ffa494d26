// Helpers for tests of error messages (header-only).
#pragma once

#include <gtest/gtest.h>

#include <exception>
#include <string>

namespace graspose::testing {

/// Runs `statement`, expects it to throw `Exception` (or a subclass), and returns the message;
/// records a test failure and returns "" if it throws another std::exception or nothing.
template <typename Exception, typename Function>
std::string MessageOf(Function&& statement) {
  try {
    statement();
  } catch (const Exception& error) {
    return error.what();
  } catch (const std::exception& error) {
    ADD_FAILURE() << "threw the wrong exception type: " << error.what();
    return "";
  }
  ADD_FAILURE() << "did not throw";
  return "";
}

}  // namespace graspose::testing
