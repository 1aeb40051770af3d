// `taskphase merge OUT.db IN.db...`: copies the runs of several results databases into one.
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "shell/commands.h"
#include "store/merge.h"

namespace tp::shell {
namespace {

int merge_main(int argc, char** argv) {
  std::vector<std::string> paths;
  bool quiet = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "-q" || a == "--quiet") {
      quiet = true;
    } else if (a.size() > 1 && a[0] == '-') {
      std::fprintf(stderr, "taskphase merge: unknown option '%s' (see taskphase merge --help)\n",
                   a.c_str());
      return 2;
    } else {
      paths.push_back(a);
    }
  }
  if (paths.size() < 2) {
    std::fprintf(stderr,
                 "taskphase merge: need an output and at least one input (usage: "
                 "taskphase merge OUT.db IN.db...)\n");
    return 2;
  }
  const std::string out = paths.front();
  const std::vector<std::string> inputs(paths.begin() + 1, paths.end());
  std::error_code ec;
  const bool existed = std::filesystem::exists(out, ec);
  try {
    const store::MergeReport report = store::merge_databases(out, inputs);
    if (!quiet) {
      for (const auto& r : report.inputs) {
        std::printf("%s: %lld runs added, %lld updated, %lld unchanged", r.path.c_str(),
                    static_cast<long long>(r.runs_added), static_cast<long long>(r.runs_updated),
                    static_cast<long long>(r.runs_unchanged));
        if (r.runs_kept > 0) {
          std::printf(", %lld kept (finished in %s only)", static_cast<long long>(r.runs_kept),
                      out.c_str());
        }
        std::printf("; %lld experiments added, %lld rows written\n",
                    static_cast<long long>(r.experiments_added), static_cast<long long>(r.rows));
      }
      std::printf("%s: %lld runs\n", out.c_str(), static_cast<long long>(report.runs_total));
    }
  } catch (const store::MergeError& e) {
    std::fprintf(stderr, "taskphase merge: %s; %s was not %s\n", e.what(), out.c_str(),
                 existed ? "changed" : "created");
    return 1;
  }
  return 0;
}

}  // namespace

extern const Command command_merge{
    "merge", "[-q] OUT.db IN.db...", "merge results databases into one",
    "Copies every experiment, run, phase, metric, episode and checkpoint of the inputs into\n"
    "OUT.db (created if missing), in one transaction: after an error OUT.db is as it was.\n\n"
    "  - Run ids are renumbered; experiments with the same name become one.\n"
    "  - A run is identified by (name, domain, algorithm, seed, config, started_at), none of "
    "which\n"
    "    a resume changes. A run already in OUT.db is not copied again, so merging the same input\n"
    "    twice adds nothing; it is replaced when the input holds a different copy of it (merged\n"
    "    while unfinished, merged again after it went on), unless only OUT.db's copy is finished.\n"
    "  - Inputs are opened read-only and must be taskphase results databases of this build's\n"
    "    schema version; a missing file, another kind of file, another schema version or a\n"
    "    locked OUT.db is an error naming the file.\n\n"
    "options:\n"
    "  -q, --quiet   print nothing on success (by default: what each input added)\n\n"
    "exit status: 0 on success, 1 if the merge was refused, 2 for bad arguments.\n",
    merge_main};

}  // namespace tp::shell
