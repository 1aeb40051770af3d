// Fuzz harness: run checkpoints (scripts/lib/checkpoint.lua unpack), the blob a resume reads.
#include <string>

#include "tests/fuzz/fuzz_lua.h"

namespace {

const std::string kSetup = std::string("package.path = '") + TP_SOURCE_DIR +
                           R"(/scripts/?.lua;' .. package.path
  checkpoint = require("lib.checkpoint")
  function fuzz_one(input)
    local state = checkpoint.unpack(input)
    assert(type(state) == "table")
  end
)";

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  tp::fuzz::run_lua_input(kSetup.c_str(), data, size);
  return 0;
}
