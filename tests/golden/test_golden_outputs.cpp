// Golden outputs of the built-in policies: taskphase.evaluate, `taskphase render` and
// tank_step_bench's per-episode table, each bit-identical to tests/golden/*.txt.
#include "tests/golden/golden_util.h"

namespace tp::test {
namespace {

// A command's stdout without the lines naming files it wrote (their paths are temporary).
std::string without_wrote(const std::string& out) {
  std::string kept;
  for (const auto& line : split_lines(out))
    if (line.rfind("wrote ", 0) != 0) kept += line + "\n";
  return kept;
}

TEST(GoldenOutputs, EvaluateBuiltinPolicies) {
  expect_golden("evaluate", run_golden_case("evaluate"));
}

TEST(GoldenOutputs, Render) {
  TempDir dir;
  std::string text;
  for (const std::string domain : {"tank", "pickplace", "slide", "reach"}) {
    for (const std::string policy : {"demonstrator", "random", "idle"}) {
      std::vector<std::string> args{"render", domain, "--policy", policy,
                                    "--seed", "2",    "-o",       dir.file("x.png")};
      if (domain == "tank") args.insert(args.end(), {"--steps", "300"});
      const auto r = run_taskphase(dir, args);
      ASSERT_EQ(r.exit_code, 0) << r.err;
      text += "# render " + domain + " " + policy + "\n" + without_wrote(r.out);
    }
  }
  expect_golden("render", text);
}

TEST(GoldenOutputs, TankStepBenchEpisodes) {
  TempDir dir;
  std::string text;
  for (const std::string policy : {"demonstrator", "random", "idle"}) {
    Process p({TP_TANK_STEP_BENCH_BIN, "--episodes", "2", "--seed", "4", "--policy", policy}, dir,
              "", {}, "bench");
    const auto r = p.wait(120);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    text += "# tank_step_bench " + policy + "\n" + r.out;
  }
  expect_golden("tank_step_bench", text);
}

}  // namespace
}  // namespace tp::test
