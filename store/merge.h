// Merging results databases: runs and everything they logged, copied into one database.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace tp::store {

// A merge that cannot be done (missing file, not a results database, other schema version, a
// locked output); the output database is left as it was.
struct MergeError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// What one input contributed.
struct MergeInputReport {
  std::string path;
  int64_t experiments_added = 0;
  int64_t runs_added = 0;
  int64_t runs_updated = 0;    // already in the output, replaced by the input's newer copy
  int64_t runs_unchanged = 0;  // already in the output with the same content
  int64_t runs_kept = 0;       // already in the output as finished while the input's copy is not
  int64_t rows = 0;            // phase, metric, episode and checkpoint rows written
};

struct MergeReport {
  std::vector<MergeInputReport> inputs;
  int64_t runs_total = 0;  // runs in the output after the merge
};

struct MergeOptions {
  // How long to wait for another writer of the output to finish before giving up.
  int busy_timeout_ms = 10000;
};

// Copies every experiment, run, phase, metric, episode and checkpoint of `inputs` into `out`
// (created if missing) in one transaction: on any error nothing is written and a newly created
// `out` is removed. Ids are renumbered; experiments are matched by name. A run is identified by
// (name, domain, algorithm, seed, config, started_at), which no resume changes: a run already in
// `out` is not copied again, and is replaced when the input holds a different copy of it (the same
// run merged again after it went on), unless only `out`'s copy is finished. Inputs are opened
// read-only and must have this build's schema version.
MergeReport merge_databases(const std::string& out, const std::vector<std::string>& inputs,
                            const MergeOptions& options = {});

}  // namespace tp::store
