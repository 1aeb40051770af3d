// Fuzz harness: Config from Lua option tables, as every binding reads them (taskphase.make,
// taskphase.ppo, taskphase.evaluate).
#include "tests/fuzz/fuzz_lua.h"

namespace {

constexpr const char* kSetup = R"(
  local env = taskphase.make("tank", {n = 2, seed = 1, threads = 1, episode_steps = 16})
  -- Keep the batches small (the fuzzer looks for parser faults, not slow valid runs) and keep
  -- file names out (map=/model_file= could name /dev/stdin; the file formats have harnesses).
  local function small(t, batch)
    if batch then
      if math.type(t.n) ~= "integer" or t.n > 4 or t.n < 1 then t.n = 2 end
      t.threads = 1
    end
    t.map, t.model_file = nil, nil
    if type(t.episode_steps) == "number" and t.episode_steps > 64 then t.episode_steps = 64 end
    if type(t.max_steps) == "number" and t.max_steps > 64 then t.max_steps = 64 end
    return t
  end
  local users = {
    function(t) taskphase.make("tank", small(t, true)) end,
    function(t) taskphase.make("slide", small(t, true)) end,
    function(t) taskphase.ppo(env, t) end,
    function(t)
      t.episodes, t.threads = 1, 1
      if type(t.config) == "table" then small(t.config) end
      taskphase.evaluate("tank", t)
    end,
  }
  -- The input is the inside of a table constructor, evaluated with no globals and an
  -- instruction budget, so it can build any nesting of values but call no library function.
  function fuzz_one(input)
    local which = (input:byte(1) or 0) % #users + 1
    local chunk = load("return {" .. input:sub(2) .. "}", "options", "t", {})
    if not chunk then return end
    local co = coroutine.create(chunk)
    debug.sethook(co, function() error("instruction budget exceeded") end, "", 10000)
    local ok, t = coroutine.resume(co)
    if not ok or type(t) ~= "table" then return end
    users[which](t)
  end
)";

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  tp::fuzz::run_lua_input(kSetup, data, size);
  return 0;
}
