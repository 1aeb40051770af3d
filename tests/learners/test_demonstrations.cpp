// Demonstration files: recorded, written and read back value for value; as AIRL's expert buffer
// and HER's demonstration buffer; damaged and ill-shaped archives refused by name.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "batch/vec_env.h"
#include "core/config.h"
#include "core/npz.h"
#include "engine/registry.h"
#include "learners/demonstrations.h"
#include "learners/expert_buffer.h"
#include "learners/off_policy_agent.h"

namespace tp {
namespace {

Demonstrations record_slide(int episodes) {
  VecEnv env(make_domain("slide", 3, Config{}), 11, 1);
  return record_demonstrations(env, "slide", episodes);
}

std::string temp_path(const char* name) {
  return (std::string(::testing::TempDir()) + "/") + name;
}

std::string file_bytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

TEST(Demonstrations, WrittenAndReadBackValueForValue) {
  const Demonstrations d = record_slide(5);
  ASSERT_EQ(d.trajectories(), 5);
  EXPECT_EQ(d.obs.size(), size_t(d.steps() + 5) * d.obs_dim);
  EXPECT_EQ(d.achieved.size(), size_t(d.steps() + 5) * d.goal_dim);
  const std::string path = temp_path("demos_roundtrip.npz");
  write_demonstrations(d, path);
  const Demonstrations r = read_demonstrations(path);
  EXPECT_EQ(r.domain, "slide");
  EXPECT_EQ(r.obs_dim, d.obs_dim);
  EXPECT_EQ(r.act_dim, d.act_dim);
  EXPECT_EQ(r.goal_dim, d.goal_dim);
  EXPECT_EQ(r.obs, d.obs);
  EXPECT_EQ(r.acts, d.acts);
  EXPECT_EQ(r.rews, d.rews);
  EXPECT_EQ(r.achieved, d.achieved);
  EXPECT_EQ(r.terminal, d.terminal);
  EXPECT_EQ(r.start, d.start);
  EXPECT_EQ(r.checksum(), d.checksum());
  std::remove(path.c_str());
}

TEST(Demonstrations, AsAirlsExpertBufferEveryTransitionAndItsEnd) {
  const Demonstrations d = record_slide(4);
  const ExpertBuffer e = ExpertBuffer::from_demonstrations(d);
  ASSERT_EQ(e.size(), d.steps());
  ASSERT_EQ(e.episodes().size(), 4u);
  int64_t k = 0;
  for (int j = 0; j < d.trajectories(); ++j) {
    double ret = 0;
    for (int64_t t = 0; t < d.length(j); ++t, ++k) {
      const bool last = t + 1 == d.length(j);
      for (int c = 0; c < d.obs_dim; ++c) {
        ASSERT_EQ(e.obs(k)[c], d.obs_at(j, t)[c]);
        ASSERT_EQ(e.next_obs(k)[c], d.obs_at(j, t + 1)[c]) << "s' of step " << t << " of " << j;
      }
      for (int c = 0; c < d.act_dim; ++c) ASSERT_EQ(e.action(k)[c], d.act_at(j, t)[c]);
      EXPECT_EQ(e.terminated(k), last && d.terminal[size_t(j)]);
      EXPECT_EQ(e.truncated(k), last && !d.terminal[size_t(j)]);
      ret += d.rew_at(j, t);
    }
    EXPECT_DOUBLE_EQ(e.episodes()[size_t(j)].ret, ret);
  }
}

TEST(Demonstrations, FillHersDemonstrationBufferAndRefuseWhatTheyCannotServe) {
  const Demonstrations d = record_slide(6);
  VecEnv env(make_domain("slide", 2, Config{}), 3, 1);
  OffPolicyDef def = off_policy_defaults("her");
  def.ddpg.hidden = {16};  // small networks: the buffers are under test
  def.demo_episodes = 4;
  OffPolicyAgent agent(def, env);
  agent.use_demonstrations(d, "d.npz");
  ASSERT_NE(agent.demo_buffer(), nullptr);
  EXPECT_EQ(agent.demo_buffer()->size(), d.start[4]);
  EXPECT_EQ(agent.demo_buffer()->episodes(), 4);
  EXPECT_EQ(agent.total_env_steps(), 0) << "a file's steps are not this run's env steps";
  // The last step of each trajectory keeps the file's next observation and achieved goal.
  const ReplayBuffer& b = *agent.demo_buffer();
  const int64_t last = b.index(d.start[1] - 1);
  for (int c = 0; c < d.obs_dim; ++c) EXPECT_EQ(b.next_obs(last)[c], d.obs_at(0, d.length(0))[c]);
  for (int c = 0; c < d.goal_dim; ++c)
    EXPECT_EQ(b.achieved(last)[c], d.achieved_at(0, d.length(0))[c]);
  EXPECT_THROW(agent.use_demonstrations(d, "d.npz"), ConfigError);  // already held

  def.demo_episodes = 7;
  OffPolicyAgent too_many(def, env);
  EXPECT_THROW(too_many.use_demonstrations(d, "d.npz"), ConfigError);
  def.demo_episodes = 2;
  def.demo_resets = 0.5;
  OffPolicyAgent resets(def, env);
  EXPECT_THROW(resets.use_demonstrations(d, "d.npz"), ConfigError);
  def.demo_resets = 0;
  Demonstrations no_goals = d;
  no_goals.goal_dim = 0;
  no_goals.achieved.clear();
  OffPolicyAgent goals(def, env);
  try {
    goals.use_demonstrations(no_goals, "d.npz");
    ADD_FAILURE() << "demonstrations without achieved goals were taken for HER";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("achieved_goals"), std::string::npos) << e.what();
  }
  VecEnv pick(make_domain("pickplace", 2, Config{}), 3, 1);
  OffPolicyAgent other(def, pick);
  EXPECT_THROW(other.use_demonstrations(d, "d.npz"), std::runtime_error);
}

// parse_demonstrations of `bytes` throws a message containing `word`.
void expect_refused(const std::string& bytes, const std::string& word) {
  try {
    parse_demonstrations(bytes, "bad.npz");
    ADD_FAILURE() << "accepted; expected an error naming '" << word << "'";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(word), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("bad.npz"), std::string::npos) << e.what();
  }
}

// An archive of one valid trajectory set with one array replaced (or dropped with an empty shape).
std::string archive(const std::string& replace, const std::vector<float>& values,
                    const std::vector<int>& shape) {
  NpzWriter w;
  auto add = [&](const std::string& name, const std::vector<float>& v, const std::vector<int>& s) {
    if (name == replace) {
      if (!shape.empty()) w.add(name, values, shape);
    } else {
      w.add(name, v, s);
    }
  };
  add("obs", std::vector<float>(5 * 2, 0.5f), {5, 2});  // 2 trajectories of 2 and 1 steps
  add("acts", std::vector<float>(3, 0.1f), {3, 1});
  add("rews", std::vector<float>(3, 0.0f), {3});
  w.add_bools("terminal", {1, 0}, {2});
  if (replace == "indices") {
    w.add_int64("indices", {3}, {1});
  } else {
    w.add_int64("indices", {2}, {1});
  }
  const std::string path = temp_path("demos_archive.npz");
  w.write(path);
  std::string bytes = file_bytes(path);
  std::remove(path.c_str());
  return bytes;
}

TEST(Demonstrations, DamagedOrIllShapedArchivesAreRefusedByName) {
  const std::string good = archive("", {}, {});
  const Demonstrations d = parse_demonstrations(good, "good.npz");
  EXPECT_EQ(d.trajectories(), 2);
  EXPECT_EQ(d.length(0), 2);
  EXPECT_EQ(d.length(1), 1);
  EXPECT_EQ(d.domain, "");

  expect_refused("", "not a .npz");
  expect_refused(std::string(100, 'x'), "no zip directory");
  expect_refused(good.substr(0, good.size() / 2), "");
  std::string flipped = good;
  flipped[80] ^= 0x20;  // inside the first entry's data
  expect_refused(flipped, "CRC");
  expect_refused(archive("acts", {}, {}), "'acts' is missing");
  expect_refused(archive("obs", std::vector<float>(8, 0.0f), {4, 2}), "need 5");
  expect_refused(archive("acts", std::vector<float>(3, 0.0f), {3}), "2-D");
  expect_refused(archive("indices", {}, {}), "increase strictly");
  std::vector<float> nan(3, 0.1f);
  nan[1] = std::numeric_limits<float>::quiet_NaN();
  expect_refused(archive("acts", nan, {3, 1}), "non-finite value at row 1");
  expect_refused(archive("rews", std::vector<float>(2, 0.0f), {2}), "one value per step");
}

TEST(Demonstrations, AFileMustFitTheEnv) {
  const Demonstrations d = record_slide(2);
  EXPECT_NO_THROW(check_demonstrations_fit(d, "d.npz", "slide", d.obs_dim, d.act_dim, 3, true));
  EXPECT_THROW(check_demonstrations_fit(d, "d.npz", "tank", d.obs_dim, d.act_dim, 0, false),
               std::runtime_error);
  EXPECT_THROW(check_demonstrations_fit(d, "d.npz", "slide", d.obs_dim + 1, d.act_dim, 3, false),
               std::runtime_error);
  EXPECT_THROW(check_demonstrations_fit(d, "d.npz", "slide", d.obs_dim, d.act_dim, 4, true),
               std::runtime_error);
}

}  // namespace
}  // namespace tp
