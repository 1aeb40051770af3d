// numpy's .npz archives from C++: written as named float32 arrays and strings, each a .npy file in
// an uncompressed zip, so numpy.load reads them with nothing else installed; read as numpy.savez
// and savez_compressed write them (stored or deflated entries, ZIP64 fields, .npy versions 1-3).
#pragma once

#include <cstdint>
#include <string>
#include <utility>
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

// One .npy array of an archive: its dtype as numpy spells it ('<f4', '<f8', '<i8', '|b1', '|S5'),
// its shape and its raw little-endian C-order bytes.
struct NpyArray {
  std::string descr;
  std::vector<int64_t> shape;
  std::string bytes;
  int64_t count() const;  // product of the shape (1 for a 0-d array)
};

// Reads a whole archive at construction; every error names the file and the entry. Object arrays
// (pickled, dtype '|O': imitation's `infos`) are listed but cannot be read.
class NpzReader {
 public:
  explicit NpzReader(const std::string& path);
  // An archive already in memory; `name` stands for the file in messages.
  static NpzReader parse(const std::string& bytes, const std::string& name);

  const std::string& path() const { return path_; }
  bool has(const std::string& name) const;
  std::vector<std::string> names() const;
  const NpyArray& array(const std::string& name) const;

  // The array's values converted, with its shape in *shape (if given): floats from float32 or
  // float64 (values out of float's range are an error), integers from any integer or bool dtype,
  // bools from bool or integers (nonzero is true), text from a 0-d byte or unicode string.
  std::vector<float> floats(const std::string& name, std::vector<int64_t>* shape = nullptr) const;
  std::vector<int64_t> integers(const std::string& name,
                                std::vector<int64_t>* shape = nullptr) const;
  std::vector<uint8_t> bools(const std::string& name, std::vector<int64_t>* shape = nullptr) const;
  std::string text(const std::string& name) const;

 private:
  NpzReader() = default;
  void read(const std::string& bytes);
  [[noreturn]] void fail(const std::string& name, const std::string& what) const;
  std::string path_;
  std::vector<std::pair<std::string, NpyArray>> arrays_;  // names without ".npy"
};

}  // namespace tp
