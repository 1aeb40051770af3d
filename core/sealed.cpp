// The checksummed envelope of core/sealed.h.
#include "core/sealed.h"

#include <array>
#include <cstring>
#include <stdexcept>

namespace tp {
namespace {

constexpr char kTag[8] = {'T', 'P', 'S', 'E', 'A', 'L', '1', '\0'};
constexpr size_t kHeader = 8 + 8 + 4 + 4;

constexpr std::array<uint32_t, 256> make_table() {
  std::array<uint32_t, 256> t{};
  for (uint32_t i = 0; i < 256; ++i) {
    uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    t[i] = c;
  }
  return t;
}
constexpr std::array<uint32_t, 256> kTable = make_table();

}  // namespace

uint32_t crc32(const uint8_t* data, size_t size) {
  uint32_t c = 0xFFFFFFFFu;
  for (size_t i = 0; i < size; ++i) c = kTable[(c ^ data[i]) & 0xFF] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

std::vector<uint8_t> seal(const void* payload, size_t size) {
  std::vector<uint8_t> out(kHeader + size);
  const uint64_t n = size;
  const uint32_t crc = crc32(static_cast<const uint8_t*>(payload), size);
  const uint32_t zero = 0;
  std::memcpy(out.data(), kTag, 8);
  std::memcpy(out.data() + 8, &n, 8);
  std::memcpy(out.data() + 16, &crc, 4);
  std::memcpy(out.data() + 20, &zero, 4);
  if (size) std::memcpy(out.data() + kHeader, payload, size);
  return out;
}

bool is_sealed(const void* data, size_t size) {
  return size >= 8 && std::memcmp(data, kTag, 8) == 0;
}

Unsealed unseal(const void* data, size_t size, const std::string& what) {
  const auto* p = static_cast<const uint8_t*>(data);
  if (!is_sealed(data, size)) return {p, size};
  if (size < kHeader) throw std::runtime_error(what + " is truncated (its header is incomplete)");
  uint64_t n = 0;
  uint32_t crc = 0, zero = 0;
  std::memcpy(&n, p + 8, 8);
  std::memcpy(&crc, p + 16, 4);
  std::memcpy(&zero, p + 20, 4);
  if (n != size - kHeader)
    throw std::runtime_error(what + " is damaged: its header gives " + std::to_string(n) +
                             " bytes of content, the file holds " + std::to_string(size - kHeader));
  if (zero != 0 || crc32(p + kHeader, n) != crc)
    throw std::runtime_error(what + " is damaged: its checksum does not match its content");
  return {p + kHeader, static_cast<size_t>(n)};
}

std::vector<uint8_t> unseal_copy(const void* data, size_t size, const std::string& what) {
  const Unsealed u = unseal(data, size, what);
  return std::vector<uint8_t>(u.data, u.data + u.size);
}

}  // namespace tp
