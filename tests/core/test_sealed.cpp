// The checksummed envelope (core/sealed.h): CRC-32 against published values, round trips, every
// single-bit flip and every truncation refused, unsealed (older) bytes passed through.
#include "core/sealed.h"

#include <gtest/gtest.h>

#include <string>

namespace tp {
namespace {

std::vector<uint8_t> bytes(const std::string& s) {
  return {s.begin(), s.end()};
}

TEST(Sealed, Crc32MatchesTheStandardCheckValues) {
  // The CRC-32 check value (zlib's crc32 of "123456789") and two more from zlib.
  auto crc = [](const std::string& s) {
    return crc32(reinterpret_cast<const uint8_t*>(s.data()), s.size());
  };
  EXPECT_EQ(crc("123456789"), 0xCBF43926u);
  EXPECT_EQ(crc(""), 0u);
  EXPECT_EQ(crc("The quick brown fox jumps over the lazy dog"), 0x414FA339u);
}

TEST(Sealed, RoundTripsAnyPayloadIncludingAnEmptyOne) {
  for (const std::string& s :
       {std::string(), std::string("x"), std::string(1000, '\0'), std::string("TPSEAL1")}) {
    const auto sealed = seal(bytes(s));
    EXPECT_EQ(sealed.size(), s.size() + 24);
    EXPECT_TRUE(is_sealed(sealed.data(), sealed.size()));
    EXPECT_EQ(unseal_copy(sealed.data(), sealed.size(), "test blob"), bytes(s));
  }
}

TEST(Sealed, EverySingleBitFlipIsRefusedWithTheNameOfTheBlob) {
  const auto good = seal(bytes("a snapshot of 32 bytes, or so..."));
  for (size_t i = 8; i < good.size(); ++i) {  // the tag itself: see the next test
    for (int bit = 0; bit < 8; ++bit) {
      auto bad = good;
      bad[i] ^= uint8_t(1u << bit);
      try {
        unseal(bad.data(), bad.size(), "env state");
        ADD_FAILURE() << "a flip of bit " << bit << " of byte " << i << " was accepted";
      } catch (const std::runtime_error& e) {
        EXPECT_EQ(std::string(e.what()).rfind("env state is damaged", 0), 0u) << e.what();
      }
    }
  }
}

TEST(Sealed, TruncatedOrExtendedBytesAreRefused) {
  const auto good = seal(bytes("payload"));
  for (size_t n = 8; n < good.size(); ++n)
    EXPECT_THROW(unseal(good.data(), n, "PPO checkpoint"), std::runtime_error) << n << " bytes";
  auto longer = good;
  longer.push_back(0);
  EXPECT_THROW(unseal(longer.data(), longer.size(), "PPO checkpoint"), std::runtime_error);
}

TEST(Sealed, BytesWithoutTheTagPassThroughUnchanged) {
  // Files written before the envelope: their own magic and checks apply after this.
  for (const std::string& s :
       {std::string(), std::string("TPPO...."), std::string("TPSEAL2 ...")}) {
    const auto b = bytes(s);
    EXPECT_FALSE(is_sealed(b.data(), b.size()));
    EXPECT_EQ(unseal_copy(b.data(), b.size(), "x"), b);
  }
  // A damaged tag makes the bytes look older; the decoder behind then refuses them (tested per
  // format in tests/learners/test_learners_lua.cpp).
  auto damaged = seal(bytes("payload"));
  damaged[0] ^= 1;
  EXPECT_FALSE(is_sealed(damaged.data(), damaged.size()));
}

}  // namespace
}  // namespace tp
