// The run checkpoint's framing: Lua's string.pack layout byte for byte, both ranks formats, and
// every truncation refused with the part it hit.
#include <gtest/gtest.h>

#include <string>

#include "store/run_checkpoint.h"

namespace tp::store {
namespace {

// What string.pack("<s4", s) writes.
std::string s4(const std::string& s) {
  std::string out;
  for (int k = 0; k < 4; ++k) out += static_cast<char>((s.size() >> (8 * k)) & 0xff);
  return out + s;
}

TEST(RunCheckpoint, WritesStringPacksLayout) {
  RunCheckpoint c;
  c.lua = "{[\"loop\"]={},}";
  c.agent = std::string("A\0B", 3);
  c.env = "E";
  EXPECT_EQ(pack_run_checkpoint(c), s4("TPCK1") + s4(c.lua) + s4(c.agent) + s4("E") + s4(""));
  c.ranks = std::vector<RankState>{{"a1", "e1", ""}, {"a2", "e2", "d2"}};
  EXPECT_EQ(pack_run_checkpoint(c), s4("TPCK1") + s4(c.lua) + s4(c.agent) + s4("E") + s4("") +
                                        s4("TPRANKS2") + std::string("\x02\0\0\0", 4) + s4("a1") +
                                        s4("e1") + s4("") + s4("a2") + s4("e2") + s4("d2"));
}

TEST(RunCheckpoint, RoundTripsWithAndWithoutRanks) {
  RunCheckpoint c;
  c.lua = "{}";
  c.agent = "agent";
  c.env = "env";
  c.airl = "airl";
  RunCheckpoint back = unpack_run_checkpoint(pack_run_checkpoint(c));
  EXPECT_EQ(back.lua, "{}");
  EXPECT_EQ(back.agent, "agent");
  EXPECT_EQ(back.env, "env");
  EXPECT_EQ(back.airl, "airl");
  EXPECT_FALSE(back.ranks.has_value());
  c.ranks = std::vector<RankState>{{"a1", "e1", "d1"}};
  back = unpack_run_checkpoint(pack_run_checkpoint(c));
  ASSERT_TRUE(back.ranks.has_value());
  ASSERT_EQ(back.ranks->size(), 1u);
  EXPECT_EQ((*back.ranks)[0].agent, "a1");
  EXPECT_EQ((*back.ranks)[0].env, "e1");
  EXPECT_EQ((*back.ranks)[0].airl, "d1");
}

TEST(RunCheckpoint, ReadsTheRanksFormatWithoutAirl) {
  const std::string blob = s4("TPCK1") + s4("{}") + s4("A") + s4("E") + s4("") + s4("TPRANKS1") +
                           std::string("\x01\0\0\0", 4) + s4("a1") + s4("e1");
  const RunCheckpoint c = unpack_run_checkpoint(blob);
  ASSERT_TRUE(c.ranks.has_value());
  EXPECT_EQ((*c.ranks)[0].agent, "a1");
  EXPECT_EQ((*c.ranks)[0].airl, "");
}

TEST(RunCheckpoint, RefusesDamageByPart) {
  RunCheckpoint c;
  c.lua = "{}";
  c.agent = "agent";
  c.ranks = std::vector<RankState>{{"a1", "e1", "d1"}};
  const std::string blob = pack_run_checkpoint(c);
  const auto error_of = [](const std::string& b) {
    try {
      unpack_run_checkpoint(b);
    } catch (const RunCheckpointError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(error_of("garbage"), "checkpoint: not a taskphase run checkpoint (or truncated)");
  EXPECT_EQ(error_of(blob.substr(0, 12)),
            "checkpoint: not a taskphase run checkpoint (or truncated)");
  // Every cut inside the other ranks' part names that part.
  const size_t head =
      pack_run_checkpoint(RunCheckpoint{c.lua, c.agent, "", "", std::nullopt}).size();
  for (size_t cut = head + 1; cut < blob.size(); ++cut)
    EXPECT_EQ(error_of(blob.substr(0, cut)),
              "checkpoint: its part of the other ranks is damaged (or truncated)")
        << cut;
  EXPECT_EQ(error_of(blob + "x"),
            "checkpoint: its part of the other ranks is damaged (or truncated)");
}

}  // namespace
}  // namespace tp::store
