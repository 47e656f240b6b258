// Untrusted JSON is bounded before parsing (an adversarial test found that 100 000 nested
// arrays in a PATCH body killed the daemon).
#include <gtest/gtest.h>

#include <string>

#include "ankle/json/json_input.hpp"

namespace ankle::json {
namespace {

std::string nested(int depth) {
  return std::string(static_cast<std::size_t>(depth), '[') +
         std::string(static_cast<std::size_t>(depth), ']');
}

TEST(JsonInput, DepthCountsArraysAndObjectsButNotStrings) {
  EXPECT_EQ(nesting_depth(R"({"a":[1,{"b":2}]})", 100), 3);
  EXPECT_EQ(nesting_depth(R"({"a":"[[[[{{{{"})", 100), 1);
  EXPECT_EQ(nesting_depth(R"({"a":"\"[[[[\\"})", 100), 1) << "escaped quotes stay in the string";
  EXPECT_EQ(nesting_depth("", 100), 0);
  EXPECT_EQ(nesting_depth("]]]]", 100), 0) << "unbalanced closers do not go negative";
  EXPECT_EQ(nesting_depth(nested(1000000), 32), 33) << "stops counting past the limit";
}

TEST(JsonInput, ABombIsRefusedBeforeTheParserSeesIt) {
  nlohmann::json out;
  EXPECT_EQ(parse_input(R"({"junk":)" + nested(100000) + "}", out), InputError::too_deep);
  EXPECT_TRUE(out.is_discarded());
  EXPECT_EQ(parse_input(R"({"x":)" + nested(31) + "}", out), InputError::none);
  EXPECT_EQ(parse_input(R"({"x":)" + nested(32) + "}", out), InputError::too_deep);
}

TEST(JsonInput, SizeAndSyntax) {
  nlohmann::json out;
  EXPECT_EQ(parse_input(std::string(2 << 20, ' '), out), InputError::too_large);
  EXPECT_EQ(parse_input("{\"a\":", out), InputError::malformed);
  EXPECT_EQ(parse_input(R"({"a":[1,2]})", out), InputError::none);
  EXPECT_EQ(out["a"][1], 2);
  EXPECT_EQ(parse_input("[1]", out, {2, 32}), InputError::too_large);
}

}  // namespace
}  // namespace ankle::json
