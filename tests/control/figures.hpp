// A measured figure of a test (issue 27's numbers per mode on the simulated device): GoogleTest
// writes it as a property of the test into --gtest_output's JSON, and bench/active_figures.py
// tabulates those properties against their targets for bench/README.md. The test itself still
// asserts the target; the figure says by how much it was met.
#pragma once

#include <cstdio>

#include <gtest/gtest.h>

namespace ankle::control::test_engine {

inline void record_figure(const char* name, double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.6g", value);
  ::testing::Test::RecordProperty(name, text);
}

}  // namespace ankle::control::test_engine
