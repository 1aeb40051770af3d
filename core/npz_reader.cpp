// Reading .npz archives: the zip's central directory (ZIP64 included), stored or deflated entries
// checked by their CRC-32, and each entry's .npy header.
#include <zlib.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "core/memory_limit.h"
#include "core/npz.h"

namespace tp {
namespace {

uint64_t get_le(const std::string& s, size_t at, int bytes) {
  uint64_t v = 0;
  for (int k = bytes - 1; k >= 0; --k) v = (v << 8) | static_cast<unsigned char>(s[at + k]);
  return v;
}

struct Entry {
  std::string name;
  uint16_t method = 0;
  uint32_t crc = 0;
  uint64_t csize = 0, usize = 0, offset = 0;
};

// Throws std::runtime_error with the archive's name in front.
struct Fail {
  const std::string& path;
  [[noreturn]] void operator()(const std::string& what) const {
    throw std::runtime_error(path + ": " + what);
  }
};

std::vector<Entry> central_directory(const std::string& z, const Fail& fail) {
  if (z.size() < 22) fail("not a .npz file (too short for a zip archive)");
  // The end-of-central-directory record is within the last 22 + 65535 bytes (its comment).
  size_t eocd = std::string::npos;
  const size_t lo = z.size() > 22 + 65535 ? z.size() - 22 - 65535 : 0;
  for (size_t at = z.size() - 22 + 1; at-- > lo;)
    if (get_le(z, at, 4) == 0x06054b50) {
      eocd = at;
      break;
    }
  if (eocd == std::string::npos) fail("not a .npz file (no zip directory)");
  uint64_t count = get_le(z, eocd + 10, 2), cd = get_le(z, eocd + 16, 4);
  if ((count == 0xFFFF || cd == 0xFFFFFFFF) && eocd >= 20 &&
      get_le(z, eocd - 20, 4) == 0x07064b50) {
    const uint64_t rec = get_le(z, eocd - 20 + 8, 8);
    if (rec + 56 > z.size() || get_le(z, rec, 4) != 0x06064b50) fail("damaged ZIP64 directory");
    count = get_le(z, rec + 32, 8);
    cd = get_le(z, rec + 48, 8);
  }
  std::vector<Entry> out;
  size_t at = cd;
  for (uint64_t k = 0; k < count; ++k) {
    if (at + 46 > z.size() || get_le(z, at, 4) != 0x02014b50) fail("damaged zip directory");
    Entry e;
    e.method = static_cast<uint16_t>(get_le(z, at + 10, 2));
    e.crc = static_cast<uint32_t>(get_le(z, at + 16, 4));
    e.csize = get_le(z, at + 20, 4);
    e.usize = get_le(z, at + 24, 4);
    const size_t n = get_le(z, at + 28, 2), x = get_le(z, at + 30, 2), c = get_le(z, at + 32, 2);
    e.offset = get_le(z, at + 42, 4);
    if (at + 46 + n + x + c > z.size()) fail("damaged zip directory");
    e.name = z.substr(at + 46, n);
    // ZIP64 extra field: the 8-byte values of exactly the fields saturated above, in this order.
    for (size_t p = at + 46 + n; p + 4 <= at + 46 + n + x;) {
      const size_t id = get_le(z, p, 2), len = get_le(z, p + 2, 2);
      if (id == 1) {
        size_t q = p + 4;
        auto take = [&](uint64_t& v) {
          if (v != 0xFFFFFFFF) return;
          if (q + 8 > p + 4 + len) fail("damaged ZIP64 field of " + e.name);
          v = get_le(z, q, 8);
          q += 8;
        };
        take(e.usize), take(e.csize), take(e.offset);
      }
      p += 4 + len;
    }
    out.push_back(e);
    at += 46 + n + x + c;
  }
  return out;
}

std::string entry_bytes(const std::string& z, const Entry& e, const Fail& fail) {
  if (e.offset + 30 > z.size() || get_le(z, e.offset, 4) != 0x04034b50)
    fail("damaged entry " + e.name);
  const uint64_t data = e.offset + 30 + get_le(z, e.offset + 26, 2) + get_le(z, e.offset + 28, 2);
  if (data + e.csize > z.size()) fail("entry " + e.name + " is cut short");
  std::string out;
  if (e.method == 0) {
    out = z.substr(data, e.csize);
  } else if (e.method == 8) {
    // The size is the archive's claim: checked before it is allocated.
    check_memory(double(e.usize), "entry " + e.name + " of " + fail.path);
    out.resize(e.usize);
    z_stream s{};
    if (inflateInit2(&s, -MAX_WBITS) != Z_OK) fail("zlib cannot start");
    s.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(z.data() + data));
    s.next_out = reinterpret_cast<Bytef*>(out.data());
    // zlib counts in uInt: feed and drain in pieces below 4 GiB.
    uint64_t in_left = e.csize, out_left = e.usize;
    int rc = Z_OK;
    while (rc == Z_OK) {
      const uInt in_chunk = static_cast<uInt>(std::min<uint64_t>(in_left, 1u << 30));
      const uInt out_chunk = static_cast<uInt>(std::min<uint64_t>(out_left, 1u << 30));
      s.avail_in = in_chunk;
      s.avail_out = out_chunk;
      rc = inflate(&s, Z_NO_FLUSH);
      in_left -= in_chunk - s.avail_in;
      out_left -= out_chunk - s.avail_out;
      if (rc == Z_OK && in_chunk == s.avail_in && out_chunk == s.avail_out) rc = Z_BUF_ERROR;
    }
    inflateEnd(&s);
    if (rc != Z_STREAM_END || out_left != 0) fail("entry " + e.name + " does not inflate");
  } else {
    fail("entry " + e.name + " uses zip method " + std::to_string(e.method) +
         " (only stored and deflated entries are read)");
  }
  if (out.size() != e.usize) fail("entry " + e.name + " has the wrong size");
  uLong crc = crc32(0L, Z_NULL, 0);
  for (size_t p = 0; p < out.size(); p += 1u << 30)
    crc = crc32(crc, reinterpret_cast<const Bytef*>(out.data() + p),
                static_cast<uInt>(std::min<size_t>(out.size() - p, 1u << 30)));
  if (static_cast<uint32_t>(crc) != e.crc) fail("entry " + e.name + " fails its CRC check");
  return out;
}

// The value of 'key' in a .npy header dict: a quoted string, False/True, or a tuple's text.
std::string header_value(const std::string& h, const std::string& key, const Fail& fail,
                         const std::string& name) {
  size_t at = h.find("'" + key + "'");
  if (at == std::string::npos) at = h.find("\"" + key + "\"");
  if (at == std::string::npos) fail(name + ": .npy header lacks '" + key + "'");
  at = h.find(':', at);
  if (at == std::string::npos) fail(name + ": damaged .npy header");
  ++at;
  while (at < h.size() && h[at] == ' ') ++at;
  if (at >= h.size()) fail(name + ": damaged .npy header");
  if (h[at] == '\'' || h[at] == '"') {
    const size_t end = h.find(h[at], at + 1);
    if (end == std::string::npos) fail(name + ": damaged .npy header");
    return h.substr(at + 1, end - at - 1);
  }
  if (h[at] == '(') {
    const size_t end = h.find(')', at);
    if (end == std::string::npos) fail(name + ": damaged .npy header");
    return h.substr(at + 1, end - at - 1);
  }
  size_t end = at;
  while (end < h.size() && h[end] != ',' && h[end] != '}') ++end;
  return h.substr(at, end - at);
}

NpyArray parse_npy(std::string&& bytes, const std::string& name, const Fail& fail) {
  if (bytes.size() < 10 || bytes.compare(0, 6, "\x93NUMPY") != 0)
    fail(name + " is not a .npy array");
  const int major = static_cast<unsigned char>(bytes[6]);
  if (major < 1 || major > 3)
    fail(name + ": .npy version " + std::to_string(major) + " is unknown");
  const size_t len_bytes = major == 1 ? 2 : 4;
  const size_t hlen = get_le(bytes, 8, int(len_bytes));
  const size_t start = 8 + len_bytes + hlen;
  if (start > bytes.size()) fail(name + ": .npy header is cut short");
  const std::string h = bytes.substr(8 + len_bytes, hlen);
  NpyArray a;
  a.descr = header_value(h, "descr", fail, name);
  const std::string order = header_value(h, "fortran_order", fail, name);
  std::stringstream dims(header_value(h, "shape", fail, name));
  for (std::string d; std::getline(dims, d, ',');) {
    if (d.find_first_not_of(' ') == std::string::npos) continue;
    char* end = nullptr;
    const long long v = std::strtoll(d.c_str(), &end, 10);
    if (v < 0 || (*end != '\0' && *end != ' ' && *end != 'L'))
      fail(name + ": bad shape in .npy header");
    a.shape.push_back(v);
  }
  if (order == "True" && a.shape.size() > 1)
    fail(name + " is stored in Fortran order (save it with numpy.ascontiguousarray)");
  // The data in place of the entry's bytes (no second copy of a large array).
  a.bytes = std::move(bytes);
  a.bytes.erase(0, start);
  return a;
}

size_t item_size(const std::string& descr) {
  if (descr.size() < 3) return 0;
  return static_cast<size_t>(std::strtoul(descr.c_str() + 2, nullptr, 10));
}

}  // namespace

int64_t NpyArray::count() const {
  // Saturates (a damaged header's shape must not wrap around to a size its bytes happen to have).
  int64_t n = 1;
  for (int64_t d : shape) n = d != 0 && n > (int64_t(1) << 52) / d ? (int64_t(1) << 52) : n * d;
  return n;
}

NpzReader::NpzReader(const std::string& path) : path_(path) {
  std::error_code ec;
  if (std::filesystem::exists(path, ec) && !std::filesystem::is_regular_file(path, ec))
    Fail{path_}("is not a file");
  std::ifstream f(path, std::ios::binary | std::ios::ate);
  if (!f) Fail{path_}("cannot open");
  const std::streamoff size = f.tellg();
  if (size < 0) Fail{path_}("read error");
  std::string z(static_cast<size_t>(size), '\0');
  f.seekg(0);
  if (!f.read(z.data(), std::streamsize(z.size()))) Fail{path_}("read error");
  read(z);
}

NpzReader NpzReader::parse(const std::string& bytes, const std::string& name) {
  NpzReader r;
  r.path_ = name;
  r.read(bytes);
  return r;
}

void NpzReader::read(const std::string& z) {
  const Fail fail{path_};
  for (const Entry& e : central_directory(z, fail)) {
    if (e.name.size() < 5 || e.name.compare(e.name.size() - 4, 4, ".npy") != 0) continue;
    const std::string name = e.name.substr(0, e.name.size() - 4);
    arrays_.emplace_back(name, parse_npy(entry_bytes(z, e, fail), name, fail));
  }
}

void NpzReader::fail(const std::string& name, const std::string& what) const {
  throw std::runtime_error(path_ + ": '" + name + "' " + what);
}

bool NpzReader::has(const std::string& name) const {
  for (const auto& [n, a] : arrays_)
    if (n == name) return true;
  return false;
}

std::vector<std::string> NpzReader::names() const {
  std::vector<std::string> out;
  for (const auto& [n, a] : arrays_) out.push_back(n);
  return out;
}

const NpyArray& NpzReader::array(const std::string& name) const {
  for (const auto& [n, a] : arrays_)
    if (n == name) return a;
  std::string known;
  for (const auto& [n, a] : arrays_) known += (known.empty() ? "" : ", ") + n;
  fail(name, "is missing (the archive holds: " + (known.empty() ? "nothing" : known) + ")");
}

namespace {

// Element k of a numeric array as double; the descr's byte order must be little-endian or none.
template <class T>
T element(const NpyArray& a, size_t k) {
  T v;
  std::memcpy(&v, a.bytes.data() + k * sizeof(T), sizeof(T));
  return v;
}

}  // namespace

template <class Out, class Convert>
static std::vector<Out> convert_all(const NpzReader& r, const NpyArray& a, const std::string& name,
                                    Convert&& convert) {
  const size_t n = static_cast<size_t>(a.count()), w = item_size(a.descr);
  if (a.descr.size() < 3 || (a.descr[0] != '<' && a.descr[0] != '|' && a.descr[0] != '='))
    throw std::runtime_error(r.path() + ": '" + name + "' has dtype " + a.descr +
                             " (big-endian or unknown: not read)");
  if (w == 0 || a.bytes.size() != n * w)
    throw std::runtime_error(r.path() + ": '" + name + "' holds " + std::to_string(a.bytes.size()) +
                             " bytes, its shape and dtype " + a.descr + " need " +
                             std::to_string(n * w));
  std::vector<Out> out(n);
  for (size_t k = 0; k < n; ++k) out[k] = convert(a.descr[1], w, k);
  return out;
}

std::vector<float> NpzReader::floats(const std::string& name, std::vector<int64_t>* shape) const {
  const NpyArray& a = array(name);
  if (a.descr.size() < 3 || a.descr[1] != 'f' ||
      (item_size(a.descr) != 4 && item_size(a.descr) != 8))
    fail(name, "has dtype " + a.descr + ", not float32 or float64");
  if (shape) *shape = a.shape;
  return convert_all<float>(*this, a, name, [&](char, size_t w, size_t k) {
    if (w == 4) return element<float>(a, k);
    const double v = element<double>(a, k);
    if (std::isfinite(v) && std::fabs(v) > std::numeric_limits<float>::max())
      fail(name, "holds " + std::to_string(v) + ", beyond float32's range");
    return static_cast<float>(v);
  });
}

std::vector<int64_t> NpzReader::integers(const std::string& name,
                                         std::vector<int64_t>* shape) const {
  const NpyArray& a = array(name);
  const char kind = a.descr.size() >= 3 ? a.descr[1] : '?';
  if (kind != 'i' && kind != 'u' && kind != 'b')
    fail(name, "has dtype " + a.descr + ", not an integer");
  if (shape) *shape = a.shape;
  return convert_all<int64_t>(*this, a, name, [&](char k, size_t w, size_t i) -> int64_t {
    switch (w) {
      case 1:
        return k == 'i' ? int64_t(element<int8_t>(a, i)) : int64_t(element<uint8_t>(a, i));
      case 2:
        return k == 'i' ? int64_t(element<int16_t>(a, i)) : int64_t(element<uint16_t>(a, i));
      case 4:
        return k == 'i' ? int64_t(element<int32_t>(a, i)) : int64_t(element<uint32_t>(a, i));
      case 8: {
        if (k == 'u' && element<uint64_t>(a, i) > uint64_t(INT64_MAX))
          fail(name, "holds a value beyond int64");
        return element<int64_t>(a, i);
      }
      default:
        fail(name, "has dtype " + a.descr + ", not an integer");
    }
  });
}

std::vector<uint8_t> NpzReader::bools(const std::string& name, std::vector<int64_t>* shape) const {
  std::vector<int64_t> v = integers(name, shape);
  std::vector<uint8_t> out(v.size());
  for (size_t k = 0; k < v.size(); ++k) out[k] = v[k] != 0;
  return out;
}

std::string NpzReader::text(const std::string& name) const {
  const NpyArray& a = array(name);
  if (a.count() != 1) fail(name, "is not a single string");
  if (a.descr.size() >= 3 && a.descr[1] == 'S') {
    std::string s = a.bytes;
    return s.substr(0, s.find('\0'));
  }
  if (a.descr.size() >= 3 && a.descr[1] == 'U') {  // UTF-32: keep the ASCII range, refuse the rest
    std::string s;
    for (size_t k = 0; k + 4 <= a.bytes.size(); k += 4) {
      const uint32_t c = static_cast<uint32_t>(get_le(a.bytes, k, 4));
      if (c == 0) break;
      if (c > 127) fail(name, "holds non-ASCII text");
      s += static_cast<char>(c);
    }
    return s;
  }
  fail(name, "has dtype " + a.descr + ", not a string");
}

}  // namespace tp
