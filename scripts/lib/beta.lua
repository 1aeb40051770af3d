-- Exact arithmetic for the phase variable beta: counted in millionths so sums never drift.
--
-- Summing 0.1 ten times in floating point gives 0.9999999999999999, and a test such as
-- "beta >= 1" would then never pass (phasing.md §1). Every beta in the library is therefore an
-- integer number of millionths; steps such as 0.015 and 0.001 are exact in that unit.

local M = {}

M.UNIT = 1000000

local function to_units(x, what)
  if type(x) ~= "number" or x ~= x then
    error(("%s must be a number, got %s"):format(what, tostring(x)), 3)
  end
  local u = math.floor(x * M.UNIT + 0.5)
  if math.abs(u - x * M.UNIT) > 1e-3 then
    error(("%s = %s is not a multiple of 1e-6"):format(what, tostring(x)), 3)
  end
  return u
end
M.to_units = to_units

-- A beta counter in [0, 1]: value() is always an exact multiple of 1e-6.
function M.new(beta0)
  local self = { units = to_units(beta0 or 0, "beta0") }
  if self.units < 0 or self.units > M.UNIT then
    error(("beta0 = %s is out of range; allowed [0, 1]"):format(tostring(beta0)), 2)
  end
  function self:value() return self.units / M.UNIT end
  function self:done() return self.units >= M.UNIT end
  -- Raises beta by alpha, capped at 1; returns true if it changed.
  function self:raise(alpha)
    local a = to_units(alpha, "alpha")
    if a < 0 then error("alpha must be >= 0", 2) end
    local before = self.units
    self.units = math.min(M.UNIT, self.units + a)
    return self.units ~= before
  end
  return self
end

return M
