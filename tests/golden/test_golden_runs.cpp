// Golden training runs: a temporal-phasing run on the tank and a reward-phasing run on
// pick-and-place, every logged value bit-identical to tests/golden/*.txt.
#include "tests/golden/golden_util.h"

namespace tp::test {
namespace {

TEST(GoldenRuns, TemporalPhasingTank) {
  expect_golden("tp_tank", run_golden_case("tp_tank"));
}

TEST(GoldenRuns, RewardPhasingPickplace) {
  expect_golden("rp_pickplace", run_golden_case("rp_pickplace"));
}

// agent_v1.ckpt and env_v1.state were written by the build that recorded these files; loading
// them and training on must give the recorded iterations.
TEST(GoldenRuns, OldCheckpointContinues) {
  TempDir dir;
  const auto r = run_taskphase(
      dir, {"run", std::string(TP_SOURCE_DIR) + "/tests/golden/golden.lua", "case=old_checkpoint",
            "dir=" + std::string(TP_SOURCE_DIR) + "/tests/golden"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  expect_golden("old_checkpoint", r.out);
}

// The checkpoint layouts before the field lists: PPO versions 2 and 3, AIRL states 1 and 2, as
// written by the build that recorded old_formats.txt; loading them and training on must give
// the recorded iterations.
TEST(GoldenRuns, OldFormatsContinue) {
  TempDir dir;
  const auto r = run_taskphase(
      dir, {"run", std::string(TP_SOURCE_DIR) + "/tests/golden/golden.lua", "case=old_formats",
            "dir=" + std::string(TP_SOURCE_DIR) + "/tests/golden"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  expect_golden("old_formats", r.out);
}

}  // namespace
}  // namespace tp::test
