// memory_limit_bytes / check_memory: the ceiling buffers sized from options or files are held to.
#include "core/memory_limit.h"

#include <sys/resource.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <stdexcept>

namespace tp {
namespace {

struct Limit {
  int64_t bytes = INT64_MAX;
  std::string source = "physical memory";
};

Limit find_limit() {
  Limit l;
  const long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGESIZE);
  if (pages > 0 && page > 0) l.bytes = int64_t(pages) * page;
  rlimit rl{};
  if (getrlimit(RLIMIT_AS, &rl) == 0 && rl.rlim_cur != RLIM_INFINITY &&
      int64_t(rl.rlim_cur) < l.bytes) {
    l.bytes = int64_t(rl.rlim_cur);
    l.source = "the address-space limit (ulimit -v)";
  }
  if (const char* env = std::getenv("TASKPHASE_MEMORY_MB"); env && *env) {
    char* end = nullptr;
    errno = 0;
    const long long mb = std::strtoll(env, &end, 10);
    if (errno != 0 || *end != '\0' || mb < 1 || mb > (int64_t(1) << 40))
      throw std::invalid_argument("TASKPHASE_MEMORY_MB='" + std::string(env) +
                                  "' is not a number of megabytes in [1, 2^40]");
    if (mb * (int64_t(1) << 20) < l.bytes) {
      l.bytes = mb * (int64_t(1) << 20);
      l.source = "TASKPHASE_MEMORY_MB";
    }
  }
  return l;
}

const Limit& limit() {
  static const Limit l = find_limit();
  return l;
}

std::string megabytes(double bytes) {
  return std::to_string(static_cast<long long>(bytes / double(1 << 20) + 0.5)) + " MB";
}

}  // namespace

int64_t memory_limit_bytes() {
  return limit().bytes;
}

void check_memory(double bytes, const std::string& what) {
  const Limit& l = limit();
  if (!(bytes <= double(l.bytes)))
    throw std::length_error(what + " needs " + megabytes(bytes) + ", more than the " +
                            megabytes(double(l.bytes)) + " of " + l.source);
}

}  // namespace tp
