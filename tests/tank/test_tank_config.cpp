// Tank configuration: the map format, config keys through the registry, runtime parameters and
// spaces.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <iterator>

#include "core/domain.h"
#include "engine/registry.h"
#include "tests/tank/tank_test_util.h"

namespace tp::tank {
namespace {

TEST(TankMap, EmbeddedMapIsTheSpecBlocksMap) {
  const TankModel m = parse_map(default_map_text(), "embedded");
  EXPECT_EQ(m.arena_w, 800.0);
  ASSERT_EQ(m.obstacles.size(), 4u);
  const double ob[4][2] = {{300, 300}, {500, 300}, {300, 500}, {500, 500}};
  for (int k = 0; k < 4; ++k) {
    EXPECT_EQ(m.obstacles[k].centre.x, ob[k][0]);
    EXPECT_EQ(m.obstacles[k].centre.y, ob[k][1]);
    EXPECT_EQ(m.obstacles[k].size, 50.0);
  }
  EXPECT_EQ(m.base[kBlue].centre.x, 60.0);
  EXPECT_EQ(m.base[kRed].size, 100.0);
  EXPECT_EQ(m.flag_home[kRed].centre.y, 740.0);
  EXPECT_EQ(m.flag_home[kBlue].size, 25.0);
  EXPECT_EQ(m.spawn[kBlue].x, 0.0);
  EXPECT_EQ(m.spawn[kBlue].y, 50.0);
  EXPECT_EQ(m.spawn[kRed].x, 800.0);
  EXPECT_EQ(m.frame_size(), 34);
  // The file in data/maps is the same text as the embedded copy, and loads to the same model.
  const std::string path = std::string(TP_SOURCE_DIR) + "/data/maps/blocks_1v1.map";
  std::ifstream in(path);
  const std::string file_text((std::istreambuf_iterator<char>(in)),
                              std::istreambuf_iterator<char>());
  EXPECT_EQ(file_text, default_map_text());
  const TankModel f = load_map_file(path);
  auto same_square = [](const Square& a, const Square& b) {
    return a.centre.x == b.centre.x && a.centre.y == b.centre.y && a.size == b.size;
  };
  EXPECT_EQ(f.arena_w, m.arena_w);
  EXPECT_EQ(f.arena_h, m.arena_h);
  ASSERT_EQ(f.obstacles.size(), m.obstacles.size());
  for (size_t k = 0; k < m.obstacles.size(); ++k) {
    EXPECT_TRUE(same_square(f.obstacles[k], m.obstacles[k])) << "obstacle " << k;
  }
  for (int team : {kBlue, kRed}) {
    EXPECT_TRUE(same_square(f.base[team], m.base[team])) << "base " << team;
    EXPECT_TRUE(same_square(f.flag_home[team], m.flag_home[team])) << "flag " << team;
    EXPECT_EQ(f.spawn[team].x, m.spawn[team].x);
    EXPECT_EQ(f.spawn[team].y, m.spawn[team].y);
  }
}

TEST(TankMap, MalformedMapsAreRejectedWithTheLine) {
  auto message = [](const std::string& text) {
    try {
      parse_map(text, "t.map");
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message("arena 800 800\nobstacle 1 2\n").find("t.map:2"), std::string::npos);
  EXPECT_NE(message("arena 800 800\nwall 1 2 3\n").find("unknown object kind"), std::string::npos);
  EXPECT_NE(message("arena 800 800\nbase green 1 2 3\n").find("team"), std::string::npos);
  EXPECT_NE(message("arena 800 800\n").find("missing 'base blue"), std::string::npos);
}

TEST(TankMap, AMapFileWithFewerObstaclesShrinksTheFrame) {
  const std::string path = ::testing::TempDir() + "tank_two_blocks.map";
  {
    std::ofstream f(path);
    f << "arena 800 800\nobstacle 400 300 50\nobstacle 400 500 50 # two blocks\n"
         "base blue 60 60 100\nbase red 740 740 100\nflag blue 60 60 25\nflag red 740 740 25\n"
         "spawn blue 0 50\nspawn red 800 750\n";
  }
  Config c;
  c.set("map", path);
  auto d = make_domain("tank", 2, c);
  EXPECT_EQ(d->spec().observation.dim(), 4 * 28);
  std::remove(path.c_str());
}

TEST(TankConfig, KeysAreValidatedByName) {
  Config good;
  good.set("reward_scale", 100.0);
  good.set("collision_mode", std::string("box2d_true_shapes"));
  good.set("episode_steps", 1000.0);
  good.set("strict_quirks", false);
  good.set("opponent", false);
  good.set("obs_blue_velocity", true);
  auto d = make_domain("tank", 4, good);
  EXPECT_EQ(d->spec().observation.dim(), 144);
  EXPECT_EQ(d->spec().max_episode_steps, 1000);
  EXPECT_EQ(d->get_param(3, "opponent_enabled"), 0.0);
  EXPECT_EQ(d->get_param(3, "episode_steps"), 1000.0);

  auto fails_with = [](const std::string& key, Config::Value v, const std::string& needle) {
    Config c;
    c.set(key, v);
    try {
      make_domain("tank", 1, c);
    } catch (const ConfigError& e) {
      return std::string(e.what()).find(needle) != std::string::npos;
    }
    return false;
  };
  EXPECT_TRUE(fails_with("episode_steps", 0.0, "episode_steps"));
  EXPECT_TRUE(fails_with("episode_steps", 2e7, "episode_steps"));
  EXPECT_TRUE(fails_with("collision_mode", std::string("sat"), "collision_mode"));
  EXPECT_TRUE(fails_with("reward_scale", -1.0, "reward_scale"));
  EXPECT_TRUE(fails_with("rewrd_scale", 1.0, "rewrd_scale"));
}

TEST(TankConfig, SpecDescribesTheSpacesAndTheStochasticDemonstrator) {
  auto d = make_domain("tank", 1, Config{});
  const DomainSpec& s = d->spec();
  EXPECT_EQ(s.name, "tank");
  EXPECT_EQ(s.observation.dim(), 136);
  EXPECT_EQ(s.action.dim(), 3);
  EXPECT_EQ(s.action.low[1], -1.0f);
  EXPECT_EQ(s.max_episode_steps, 20480);
  EXPECT_DOUBLE_EQ(s.demo_random_prob, 0.2);
  EXPECT_DOUBLE_EQ(s.demo_density, 0.8);
  EXPECT_DOUBLE_EQ(s.random_density, 0.1);
  EXPECT_EQ(s.idle_action, (std::vector<float>{-1.0f, 0.0f, -1.0f}));
  EXPECT_EQ(s.episode_keys[4], "score");
}

TEST(TankConfig, RuntimeParametersAreCheckedPerInstance) {
  auto d = make_domain("tank", 3, Config{});
  d->set_param(1, "opponent_enabled", 0);
  EXPECT_EQ(d->get_param(1, "opponent_enabled"), 0.0);
  EXPECT_EQ(d->get_param(0, "opponent_enabled"), 1.0);
  EXPECT_THROW(d->set_param(0, "opponent_enabled", 0.5), ConfigError);
  EXPECT_THROW(d->set_param(0, "episode_steps", 0), ConfigError);
  EXPECT_THROW(d->set_param(0, "speed", 1), ConfigError);
  EXPECT_THROW(d->set_param(5, "opponent_fire", 1), ConfigError);
  EXPECT_THROW(d->get_param(0, "nope"), ConfigError);
  EXPECT_EQ(d->param_names().size(), 3u);
}

}  // namespace
}  // namespace tp::tank
