// Map parsing for the tank game: a line-based text format, plus the default map compiled in.
#include "engine/tank/tank_model.h"

#include <fstream>
#include <sstream>
#include <stdexcept>

#include "engine/tank/tank_default_map.h"  // generated at configure time from data/maps/

namespace tp::tank {
namespace {

[[noreturn]] void fail(const std::string& origin, int line, const std::string& what) {
  throw std::runtime_error("map " + origin + ":" + std::to_string(line) + ": " + what);
}

int team_index(const std::string& word, const std::string& origin, int line) {
  if (word == "blue") return kBlue;
  if (word == "red") return kRed;
  fail(origin, line, "team must be 'blue' or 'red', got '" + word + "'");
}

}  // namespace

TankModel parse_map(const std::string& text, const std::string& origin) {
  TankModel m;
  bool have_arena = false, have_base[2] = {}, have_flag[2] = {}, have_spawn[2] = {};
  std::istringstream in(text);
  std::string raw;
  int line = 0;
  while (std::getline(in, raw)) {
    ++line;
    if (auto hash = raw.find('#'); hash != std::string::npos) raw.erase(hash);
    std::istringstream ls(raw);
    std::string kind;
    if (!(ls >> kind)) continue;
    auto read = [&](double& v, const char* what) {
      if (!(ls >> v)) fail(origin, line, std::string("expected a number for ") + what);
    };
    auto done = [&] {
      std::string extra;
      if (ls >> extra) fail(origin, line, "unexpected '" + extra + "'");
    };
    if (kind == "arena") {
      read(m.arena_w, "width");
      read(m.arena_h, "height");
      if (!(m.arena_w > 0 && m.arena_h > 0)) fail(origin, line, "arena size must be positive");
      have_arena = true;
    } else if (kind == "obstacle") {
      Square s;
      read(s.centre.x, "x");
      read(s.centre.y, "y");
      read(s.size, "size");
      if (!(s.size > 0)) fail(origin, line, "obstacle size must be positive");
      if (static_cast<int>(m.obstacles.size()) >= kMaxObstacles) {
        fail(origin, line, "at most " + std::to_string(kMaxObstacles) + " obstacles");
      }
      m.obstacles.push_back(s);
    } else if (kind == "base" || kind == "flag") {
      std::string team;
      ls >> team;
      const int k = team_index(team, origin, line);
      Square s;
      read(s.centre.x, "x");
      read(s.centre.y, "y");
      read(s.size, "size");
      if (!(s.size > 0)) fail(origin, line, kind + " size must be positive");
      if (kind == "base") {
        m.base[k] = s;
        have_base[k] = true;
      } else {
        m.flag_home[k] = s;
        have_flag[k] = true;
      }
    } else if (kind == "spawn") {
      std::string team;
      ls >> team;
      const int k = team_index(team, origin, line);
      read(m.spawn[k].x, "x");
      read(m.spawn[k].y, "y");
      have_spawn[k] = true;
    } else {
      fail(origin, line, "unknown object kind '" + kind + "' (arena, obstacle, base, flag, spawn)");
    }
    done();
  }
  if (!have_arena) fail(origin, line, "missing 'arena W H'");
  for (int k = 0; k < 2; ++k) {
    const char* team = k == kBlue ? "blue" : "red";
    if (!have_base[k]) fail(origin, line, std::string("missing 'base ") + team + " X Y SIZE'");
    if (!have_flag[k]) fail(origin, line, std::string("missing 'flag ") + team + " X Y SIZE'");
    if (!have_spawn[k]) fail(origin, line, std::string("missing 'spawn ") + team + " X Y'");
  }
  return m;
}

const std::string& default_map_text() {
  static const std::string text = kDefaultMapText;
  return text;
}

TankModel load_map_file(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw std::runtime_error("cannot open map file '" + path + "'");
  std::ostringstream ss;
  ss << f.rdbuf();
  return parse_map(ss.str(), path);
}

}  // namespace tp::tank
