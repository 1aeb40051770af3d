// Fuzz harness: demonstration archives (.npz of demos=PATH), then their use as AIRL's expert
// buffer.
#include <cstdint>
#include <cstdlib>
#include <exception>
#include <string>

#include "learners/demonstrations.h"
#include "learners/expert_buffer.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  setenv("TASKPHASE_MEMORY_MB", "512", 0);  // an archive's claimed sizes meet the rss limit
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  tp::Demonstrations d;
  try {
    d = tp::parse_demonstrations(bytes, "fuzz.npz");
  } catch (const std::exception&) {
    return 0;  // refused with a message: the expected outcome for most inputs
  }
  // What the reader accepts must index safely: every step, its next observation and its end.
  try {
    const tp::ExpertBuffer e = tp::ExpertBuffer::from_demonstrations(d);
    double s = 0;
    for (int64_t k = 0; k < e.size(); ++k) s += e.obs(k)[0] + e.next_obs(k)[0] + e.action(k)[0];
    if (s != s && e.size() < 0) return 1;  // keeps the sum from being optimised away
  } catch (const std::exception&) {
  }
  return 0;
}
