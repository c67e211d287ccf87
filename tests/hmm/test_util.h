// Helpers shared by the tests of facework::hmm.
#ifndef FACEWORK_TESTS_HMM_TEST_UTIL_H_
#define FACEWORK_TESTS_HMM_TEST_UTIL_H_

#include <gtest/gtest.h>

#include <string>

#include "tests/segmentation/test_util.h"  // ErrorMessage, TestDir

// Expects `statement` to throw facework::Error whose message contains
// `substring` (a failure shows the whole message).
#define EXPECT_ERROR_CONTAINS(statement, substring)                                   \
  do {                                                                                \
    const std::string facework_message_ = ::facework::ErrorMessage([&] { statement; }); \
    EXPECT_NE(facework_message_.find(substring), std::string::npos)                   \
        << "expected \"" << (substring) << "\" in: " << facework_message_;            \
  } while (false)

#endif  // FACEWORK_TESTS_HMM_TEST_UTIL_H_
