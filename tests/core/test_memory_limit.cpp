// core/memory_limit.h: sizes above the machine's memory are refused by name before allocating.
#include <gtest/gtest.h>
#include <unistd.h>

#include <limits>
#include <stdexcept>
#include <string>

#include "core/memory_limit.h"

namespace tp {
namespace {

TEST(MemoryLimit, IsAtMostThePhysicalMemory) {
  const int64_t phys = int64_t(sysconf(_SC_PHYS_PAGES)) * sysconf(_SC_PAGESIZE);
  EXPECT_GT(memory_limit_bytes(), 0);
  EXPECT_LE(memory_limit_bytes(), phys);
}

TEST(MemoryLimit, RefusesMoreThanTheLimitNamingWhatAsked) {
  EXPECT_NO_THROW(check_memory(1 << 20, "a small buffer"));
  EXPECT_NO_THROW(check_memory(double(memory_limit_bytes()), "exactly the limit"));
  try {
    check_memory(double(memory_limit_bytes()) * 2, "a test buffer");
    FAIL() << "twice the limit was accepted";
  } catch (const std::length_error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("a test buffer needs "), std::string::npos) << msg;
    EXPECT_NE(msg.find(" MB, more than the "), std::string::npos) << msg;
  }
  // NaN is not a size that fits.
  EXPECT_THROW(check_memory(std::numeric_limits<double>::quiet_NaN(), "nan"), std::length_error);
}

}  // namespace
}  // namespace tp
