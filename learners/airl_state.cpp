// The saved AIRL learner's outer record and its corruption checks.
#include "learners/airl_state.h"

#include <stdexcept>

#include "core/bytes.h"
#include "core/sealed.h"
#include "learners/airl.h"

namespace tp {
namespace {

constexpr const char* kStateMagic = "taskphase-airl-lua-2";
constexpr const char* kStateMagicV1 = "taskphase-airl-lua-1";  // before demonstration files

}  // namespace

std::vector<uint8_t> write_airl_state(const AirlState& s) {
  ByteWriter w;
  w.put_string(kStateMagic);
  w.put_string(s.env_name);
  w.put<int32_t>(s.demo.demos);
  w.put<int32_t>(s.demo.envs);
  w.put<int64_t>(s.demo.transitions);
  w.put<uint64_t>(s.demo.seed);
  w.put_string(s.demo.file);
  w.put_vector(s.inner);
  return seal(w.bytes());
}

AirlState read_airl_state(const void* data, size_t size) {
  const Unsealed u = unseal(data, size, "AIRL state");
  ByteReader r(u.data, u.size, "AIRL state");
  const std::string magic = r.get_string();
  if (magic != kStateMagic && magic != kStateMagicV1)
    throw std::runtime_error("not an AIRL state (wrong header)");
  AirlState out;
  out.env_name = r.get_string();
  out.demo.demos = r.get<int32_t>();
  out.demo.envs = r.get<int32_t>();
  out.demo.transitions = r.get<int64_t>();
  out.demo.seed = r.get<uint64_t>();
  if (magic == kStateMagic) out.demo.file = r.get_string();
  out.inner = r.get_vector<uint8_t>();
  r.expect_done();
  if (out.demo.demos < 1 || out.demo.demos > (1 << 24) || out.demo.envs < 1 ||
      out.demo.envs > (1 << 16) || out.demo.transitions < 1 ||
      out.demo.transitions > (int64_t(1) << 34) || out.demo.seed > (uint64_t(1) << 53)) {
    throw std::runtime_error("AIRL state is corrupt: its demonstrations (demos " +
                             std::to_string(out.demo.demos) + ", envs " +
                             std::to_string(out.demo.envs) + ", transitions " +
                             std::to_string(out.demo.transitions) + ") are out of range");
  }
  int64_t expert_size = 0;
  Airl::peek_def(out.inner, &expert_size);
  const int64_t steps = (out.demo.transitions + out.demo.envs - 1) / out.demo.envs;
  if (expert_size != steps * out.demo.envs)
    throw std::runtime_error(
        "AIRL state is corrupt: it orders " + std::to_string(out.demo.transitions) +
        " demonstration transitions (" + std::to_string(steps * out.demo.envs) + " over " +
        std::to_string(out.demo.envs) + " instances) but its discriminator was trained with " +
        std::to_string(expert_size));
  return out;
}

}  // namespace tp
