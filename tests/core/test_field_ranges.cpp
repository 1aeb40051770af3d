// core/fields.h: a definition decoded from bytes is held to the ranges its Config reading enforces.
#include <gtest/gtest.h>

#include <limits>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/fields.h"

namespace tp {
namespace {

enum class Shade { light, dark };
inline std::span<const char* const> field_names(Shade) {
  static constexpr const char* names[] = {"light", "dark"};
  return names;
}

#define TEST_FIELDS(X)                                               \
  X(int, epochs, "epochs", 3, 1, 1000)                               \
  X(double, lr, "lr", 3e-4, 0.0, 1.0)                                \
  X(std::vector<int>, hidden, nullptr, (std::vector<int>{8}), 1, 64) \
  X(Shade, shade, "shade", Shade::light, 0, 0)                       \
  X(int, size, nullptr, 0, 0, 0)

struct TestDef {
  TEST_FIELDS(TP_FIELD_DECLARE)
};
TP_FIELD_VISITORS(TestDef, TEST_FIELDS)

std::string refusal(const TestDef& d) {
  try {
    check_field_ranges(d, "test record");
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

TEST(FieldRanges, InRangeValuesAndUnboundedFieldsPass) {
  TestDef d;
  d.size = -7;  // lo == hi: not bounded by the list
  EXPECT_EQ(refusal(d), "");
}

TEST(FieldRanges, EachKindOutOfRangeIsRefusedByName) {
  TestDef d;
  d.epochs = 1442840578;
  EXPECT_EQ(refusal(d),
            "test record field 'epochs' = 1442840578 is outside [1, 1000] (damaged file?)");
  d = TestDef{};
  d.lr = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(refusal(d).find("field 'lr' = nan is outside [0, 1]"), std::string::npos) << refusal(d);
  d = TestDef{};
  d.hidden = {8, 65};
  EXPECT_NE(refusal(d).find("field 'hidden' = 65 is outside [1, 64]"), std::string::npos);
  d = TestDef{};
  d.shade = static_cast<Shade>(5);
  EXPECT_EQ(refusal(d), "test record field 'shade' holds no known value");
}

TEST(FieldRanges, TheRecordReaderChecksWhatItDecodes) {
  TestDef bad;
  bad.epochs = 0;
  ByteWriter w;
  write_field_record(w, bad);
  ByteReader r(w.bytes(), "test");
  TestDef out;
  EXPECT_THROW(read_field_record(r, out, "test record"), std::runtime_error);
}

}  // namespace
}  // namespace tp
