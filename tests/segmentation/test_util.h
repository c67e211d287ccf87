// Helpers shared by the tests of facework::segmentation (and the CLI tests of
// its label commands): the message of an expected facework::Error, a fresh
// folder per test, and the fixtures folder.
#ifndef FACEWORK_TESTS_SEGMENTATION_TEST_UTIL_H_
#define FACEWORK_TESTS_SEGMENTATION_TEST_UTIL_H_

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "core/error.h"
#include "tests/temp_path.h"

namespace facework {

// Runs f, expects it to throw facework::Error and returns the message. Adds a
// test failure and returns "" if f returns normally; any other exception
// propagates (and fails the test).
template <typename F>
std::string ErrorMessage(F&& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected facework::Error";
  return "";
}

// A fresh, empty folder for the current test:
// <temp>/facework_<tag>_<suite>_<test>_<pid> (TempPath: removed when the test
// process exits), emptied first if it exists.
inline std::filesystem::path TestDir(const std::string& tag) {
  namespace fs = std::filesystem;
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path dir = TempPath(tag + "_" + info->test_suite_name() + "_" + info->name());
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

#ifdef FACEWORK_SEGMENTATION_DATA_DIR
// The fixtures folder, tests/data/segmentation. tests/segmentation/CMakeLists.txt
// defines FACEWORK_SEGMENTATION_DATA_DIR only for the tests that read fixtures;
// elsewhere this function does not exist.
inline std::filesystem::path SegmentationDataDir() { return FACEWORK_SEGMENTATION_DATA_DIR; }
#endif

}  // namespace facework

#endif  // FACEWORK_TESTS_SEGMENTATION_TEST_UTIL_H_
