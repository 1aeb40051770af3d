// The domain registry: every domain the engine provides, constructed by name.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "core/config.h"
#include "core/domain.h"

namespace tp {

// Creates a domain by registered name ("tank", "pickplace", "slide", "pendulum") with n instances.
// Throws ConfigError for an unknown name or invalid config (config.reject_unknown is called).
std::unique_ptr<Domain> make_domain(const std::string& name, int n, const Config& config);
std::vector<std::string> domain_names();

}  // namespace tp
