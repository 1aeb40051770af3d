// The name -> factory table of every domain the engine provides.
#include "engine/registry.h"

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "engine/arm/arm_domain.h"
#include "engine/pendulum/pendulum_domain.h"
#include "engine/tank/tank_domain.h"

namespace tp {
namespace {

using Factory = std::function<std::unique_ptr<Domain>(int n, const Config& config)>;

const std::map<std::string, Factory>& factories() {
  static const std::map<std::string, Factory> table = {
      // Each domain adds one line here: {"name", make_name_domain}.
      {"tank", tank::make_tank_domain},
      {"pickplace", arm::make_pickplace_domain},
      {"slide", arm::make_slide_domain},
      {"pendulum", pendulum::make_pendulum_domain},
      {"reach", arm::make_reach_domain},
  };
  return table;
}

}  // namespace

std::unique_ptr<Domain> make_domain(const std::string& name, int n, const Config& config) {
  const auto& table = factories();
  auto it = table.find(name);
  if (it == table.end()) {
    std::string known;
    for (const auto& [k, f] : table) known += (known.empty() ? "" : ", ") + k;
    throw ConfigError("unknown domain '" + name + "'; known domains: " + known);
  }
  if (n < 1 || n > (1 << 20)) {
    throw ConfigError("config key 'n' = " + std::to_string(n) + " is out of range; allowed [1, " +
                      std::to_string(1 << 20) + "]");
  }
  auto domain = it->second(n, config);
  config.reject_unknown("domain '" + name + "'");
  return domain;
}

std::vector<std::string> domain_names() {
  std::vector<std::string> out;
  for (const auto& [k, f] : factories()) out.push_back(k);
  return out;
}

}  // namespace tp
