// The run checkpoint's framing: length-prefixed parts, then optionally the other ranks'.
#include "store/run_checkpoint.h"

#include <cstdint>

namespace tp::store {
namespace {

constexpr std::string_view kMagic = "TPCK1";
constexpr std::string_view kRanksMagic = "TPRANKS2";
constexpr std::string_view kRanksMagicV1 = "TPRANKS1";

void put_u32(std::string& out, uint32_t n) {
  for (int k = 0; k < 4; ++k) out += static_cast<char>((n >> (8 * k)) & 0xff);
}

void put_part(std::string& out, std::string_view s) {
  if (s.size() > UINT32_MAX) throw RunCheckpointError("checkpoint: a part exceeds 4 GiB");
  put_u32(out, static_cast<uint32_t>(s.size()));
  out += s;
}

// Reads string.pack's parts from the blob; any shortfall is `fail`'s error.
class Parts {
 public:
  Parts(std::string_view blob, const char* fail) : blob_(blob), fail_(fail) {}
  uint32_t u32() {
    if (blob_.size() - pos_ < 4) throw RunCheckpointError(fail_);
    uint32_t n = 0;
    for (int k = 0; k < 4; ++k)
      n |= uint32_t(static_cast<unsigned char>(blob_[pos_ + k])) << (8 * k);
    pos_ += 4;
    return n;
  }
  std::string part() {
    const uint32_t n = u32();
    if (blob_.size() - pos_ < n) throw RunCheckpointError(fail_);
    std::string s(blob_.substr(pos_, n));
    pos_ += n;
    return s;
  }
  bool done() const { return pos_ >= blob_.size(); }
  void fail_with(const char* fail) { fail_ = fail; }
  [[noreturn]] void fail() const { throw RunCheckpointError(fail_); }

 private:
  std::string_view blob_;
  size_t pos_ = 0;
  const char* fail_;
};

}  // namespace

std::string pack_run_checkpoint(const RunCheckpoint& c) {
  std::string out;
  for (std::string_view s : {kMagic, std::string_view(c.lua), std::string_view(c.agent),
                             std::string_view(c.env), std::string_view(c.airl)})
    put_part(out, s);
  if (!c.ranks) return out;
  put_part(out, kRanksMagic);
  put_u32(out, static_cast<uint32_t>(c.ranks->size()));
  for (const RankState& r : *c.ranks) {
    put_part(out, r.agent);
    put_part(out, r.env);
    put_part(out, r.airl);
  }
  return out;
}

RunCheckpoint unpack_run_checkpoint(std::string_view blob) {
  Parts p(blob, "checkpoint: not a taskphase run checkpoint (or truncated)");
  if (p.part() != kMagic) p.fail();
  RunCheckpoint c;
  c.lua = p.part();
  c.agent = p.part();
  c.env = p.part();
  c.airl = p.part();
  if (p.done()) return c;
  p.fail_with("checkpoint: its part of the other ranks is damaged (or truncated)");
  const std::string magic = p.part();
  if (magic != kRanksMagic && magic != kRanksMagicV1) p.fail();
  const uint32_t n = p.u32();
  c.ranks.emplace();
  for (uint32_t r = 0; r < n; ++r) {
    RankState s;
    s.agent = p.part();
    s.env = p.part();
    if (magic == kRanksMagic) s.airl = p.part();
    c.ranks->push_back(std::move(s));
  }
  if (!p.done()) p.fail();
  return c;
}

}  // namespace tp::store
