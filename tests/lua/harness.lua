-- A minimal test harness for Lua-level tests run through the real `taskphase` binary.
local M = { passed = 0, failed = 0 }

function M.test(name, fn)
  local ok, err = xpcall(fn, debug.traceback)
  if ok then
    M.passed = M.passed + 1
    print("[ OK ] " .. name)
  else
    M.failed = M.failed + 1
    print("[FAIL] " .. name .. "\n" .. tostring(err))
  end
end

function M.eq(a, b, what)
  if a ~= b then error(("%s: expected %s, got %s"):format(what or "value", tostring(b), tostring(a)), 2) end
end

function M.near(a, b, tol, what)
  if type(a) ~= "number" or math.abs(a - b) > tol then
    error(("%s: expected %s ± %s, got %s"):format(what or "value", tostring(b), tostring(tol), tostring(a)), 2)
  end
end

function M.raises(fn, pattern, what)
  local ok, err = pcall(fn)
  if ok then error((what or "call") .. ": expected an error", 2) end
  if pattern and not tostring(err):find(pattern) then
    error(("%s: error '%s' does not mention '%s'"):format(what or "call", tostring(err), pattern), 2)
  end
end

-- Prints the closing line and exits non-zero when anything failed.
function M.finish()
  print(("%d passed, %d failed"):format(M.passed, M.failed))
  os.exit(M.failed == 0 and 0 or 1)
end

return M
