// numpy's .npz archives written from C++: named float32 arrays and strings, each a .npy file in an
// uncompressed zip, so numpy.load reads them with nothing else installed.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace tp {

class NpzWriter {
 public:
  // A float32 array of the given shape (row-major; the product of shape is data.size()).
  void add(const std::string& name, const std::vector<float>& data, const std::vector<int>& shape);
  // A 0-d byte string (numpy: array(b'...'), .item().decode() gives the text).
  void add_text(const std::string& name, const std::string& text);
  // int64 and bool arrays.
  void add_int64(const std::string& name, const std::vector<int64_t>& data,
                 const std::vector<int>& shape);
  void add_bools(const std::string& name, const std::vector<uint8_t>& data,
                 const std::vector<int>& shape);
  // Writes the archive (beside, then renamed over `path`); throws std::runtime_error on failure.
  void write(const std::string& path) const;

 private:
  struct Entry {
    std::string name;  // "NAME.npy"
    std::string bytes;
  };
  std::vector<Entry> entries_;
};

}  // namespace tp
