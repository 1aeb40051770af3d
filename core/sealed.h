// A checksummed envelope around snapshots and checkpoints: damage is refused before decoding.
//
// Layout: the 8-byte tag "TPSEAL1\0", the payload's size (uint64), its CRC-32 (IEEE 802.3, as zlib
// computes it) and 4 zero bytes, then the payload. Bytes that do not start with the tag are taken
// as written before the envelope existed and passed through unchanged, so older files still load
// (their own magic, version and range checks then apply).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace tp {

uint32_t crc32(const uint8_t* data, size_t size);

// The payload wrapped in the envelope.
std::vector<uint8_t> seal(const void* payload, size_t size);
inline std::vector<uint8_t> seal(const std::vector<uint8_t>& payload) {
  return seal(payload.data(), payload.size());
}

// True when the bytes start with the envelope's tag.
bool is_sealed(const void* data, size_t size);

// The payload of sealed bytes, after checking its size and checksum; unsealed bytes as they are.
// A mismatch throws std::runtime_error naming `what` ("PPO checkpoint", "env state", ...).
struct Unsealed {
  const uint8_t* data;
  size_t size;
};
Unsealed unseal(const void* data, size_t size, const std::string& what);
std::vector<uint8_t> unseal_copy(const void* data, size_t size, const std::string& what);

}  // namespace tp
