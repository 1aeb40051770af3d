// .npy version 1.0 headers and a stored (method 0) zip with CRC-32, as numpy.savez writes them.
#include "core/npz.h"

#include <cstdio>
#include <stdexcept>

namespace tp {
namespace {

uint32_t crc32(const std::string& s) {
  uint32_t c = 0xFFFFFFFFu;
  for (unsigned char b : s) {
    c ^= b;
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
  }
  return ~c;
}

void put16(std::string& o, uint32_t v) {
  o += char(v & 0xff);
  o += char((v >> 8) & 0xff);
}
void put32(std::string& o, uint32_t v) {
  put16(o, v & 0xffff);
  put16(o, v >> 16);
}

// The .npy file: magic, version 1.0, a header dict padded with spaces to a multiple of 64 bytes
// and ended by a newline, then the data.
std::string npy(const std::string& descr, const std::vector<int>& shape, const std::string& data) {
  // Python's tuple syntax: (), (3,), (3, 4).
  std::string dims;
  for (size_t k = 0; k < shape.size(); ++k) dims += (k ? ", " : "") + std::to_string(shape[k]);
  if (shape.size() == 1) dims += ",";
  std::string header =
      "{'descr': '" + descr + "', 'fortran_order': False, 'shape': (" + dims + "), }";
  const size_t total = 10 + header.size() + 1;
  header.append((64 - total % 64) % 64, ' ');
  header += '\n';
  std::string out = "\x93NUMPY";
  out += char(1);
  out += char(0);
  put16(out, static_cast<uint32_t>(header.size()));
  return out + header + data;
}

// The raw little-endian bytes of `data`, checked against `shape` (x86-64 and numpy's '<').
template <class T>
std::string array_bytes(const std::string& name, const std::vector<T>& data,
                        const std::vector<int>& shape) {
  size_t n = 1;
  for (int s : shape) n *= size_t(s);
  if (n != data.size()) throw std::logic_error("npz: " + name + " has the wrong number of values");
  return std::string(reinterpret_cast<const char*>(data.data()), data.size() * sizeof(T));
}

}  // namespace

void NpzWriter::add(const std::string& name, const std::vector<float>& data,
                    const std::vector<int>& shape) {
  entries_.push_back({name + ".npy", npy("<f4", shape, array_bytes(name, data, shape))});
}

void NpzWriter::add_int64(const std::string& name, const std::vector<int64_t>& data,
                          const std::vector<int>& shape) {
  entries_.push_back({name + ".npy", npy("<i8", shape, array_bytes(name, data, shape))});
}

void NpzWriter::add_bools(const std::string& name, const std::vector<uint8_t>& data,
                          const std::vector<int>& shape) {
  std::vector<uint8_t> b(data.size());
  for (size_t k = 0; k < data.size(); ++k) b[k] = data[k] ? 1 : 0;
  entries_.push_back({name + ".npy", npy("|b1", shape, array_bytes(name, b, shape))});
}

void NpzWriter::add_text(const std::string& name, const std::string& text) {
  entries_.push_back({name + ".npy", npy("|S" + std::to_string(text.empty() ? 1 : text.size()), {},
                                         text.empty() ? std::string(1, '\0') : text)});
}

void NpzWriter::write(const std::string& path) const {
  std::string zip, central;
  for (const Entry& e : entries_) {
    if (e.bytes.size() >= 0xFFFFFFFFu) throw std::runtime_error("npz: " + e.name + " exceeds 4 GiB");
    const uint32_t crc = crc32(e.bytes), size = static_cast<uint32_t>(e.bytes.size());
    const uint32_t offset = static_cast<uint32_t>(zip.size());
    // Local file header: version 2.0, no flags, stored, no time, CRC, sizes, the name.
    put32(zip, 0x04034b50);
    put16(zip, 20), put16(zip, 0), put16(zip, 0), put16(zip, 0), put16(zip, 0x21);
    put32(zip, crc), put32(zip, size), put32(zip, size);
    put16(zip, static_cast<uint32_t>(e.name.size())), put16(zip, 0);
    zip += e.name;
    zip += e.bytes;
    put32(central, 0x02014b50);
    put16(central, 20), put16(central, 20), put16(central, 0), put16(central, 0);
    put16(central, 0), put16(central, 0x21);
    put32(central, crc), put32(central, size), put32(central, size);
    put16(central, static_cast<uint32_t>(e.name.size())), put16(central, 0), put16(central, 0);
    put16(central, 0), put16(central, 0), put32(central, 0), put32(central, offset);
    central += e.name;
  }
  const uint32_t central_offset = static_cast<uint32_t>(zip.size());
  zip += central;
  put32(zip, 0x06054b50);
  put16(zip, 0), put16(zip, 0);
  put16(zip, static_cast<uint32_t>(entries_.size())),
      put16(zip, static_cast<uint32_t>(entries_.size()));
  put32(zip, static_cast<uint32_t>(central.size())), put32(zip, central_offset), put16(zip, 0);
  const std::string tmp = path + ".tmp";
  FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) throw std::runtime_error("cannot write " + path);
  const bool ok = std::fwrite(zip.data(), 1, zip.size(), f) == zip.size();
  if (std::fclose(f) != 0 || !ok || std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    throw std::runtime_error("writing " + path + " failed");
  }
}

}  // namespace tp
