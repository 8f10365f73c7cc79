// The text fields of the readers: split, trimmed, parsed.
#include "common/internal/text_fields.h"

#include <gtest/gtest.h>

namespace elbowcal {
namespace {

// fields as the readers see them: trimmed, empty ones kept, a trailing separator an empty last
// field, an empty line no field at all
TEST(TextFieldsTest, SplitFieldsKeepsEmptyFieldsAndTrims) {
  using V = std::vector<std::string>;
  EXPECT_EQ(SplitFields("a, b ,c", ','), (V{"a", "b", "c"}));
  EXPECT_EQ(SplitFields("a,,c,", ','), (V{"a", "", "c", ""}));
  EXPECT_EQ(SplitFields(" x ", ','), (V{"x"}));
  EXPECT_EQ(SplitFields(",", ','), (V{"", ""}));
  EXPECT_EQ(SplitFields("", ','), V{});
  EXPECT_EQ(SplitFields("1\t2", '\t'), (V{"1", "2"}));
}

}  // namespace
}  // namespace elbowcal
