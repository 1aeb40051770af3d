// Implementation of merge_databases: validation of every input, then one transaction on the output.
#include "store/merge.h"

#include <filesystem>
#include <memory>
#include <optional>
#include <set>
#include <string_view>
#include <unordered_map>

#include "store/results_store.h"
#include "store/sqlite.h"

namespace tp::store {
namespace {

namespace fs = std::filesystem;

// The tables a run owns, each with the order that makes two copies of a run comparable row by row
// (episodes keep their insertion order: ids are renumbered but never reordered).
struct ChildTable {
  const char* name;
  const char* order;
};
constexpr ChildTable kChildTables[] = {
    {"phases", "idx"}, {"metrics", "iter, key"}, {"episodes", "iter, id"}, {"checkpoints", "iter"}};
constexpr const char* kRequiredTables[] = {"experiments", "runs",     "phases",
                                           "metrics",     "episodes", "checkpoints"};
// The columns that identify a run across databases: none of them changes when a run is resumed.
constexpr const char* kIdentity[] = {"name", "domain", "algorithm", "seed", "config", "started_at"};

std::string sql_name(std::string_view name) {
  std::string out = "\"";
  for (char c : name) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

std::string join(const std::vector<std::string>& names, std::string_view prefix = "") {
  std::string out;
  for (const auto& n : names) {
    if (!out.empty()) out += ", ";
    out += std::string(prefix) + sql_name(n);
  }
  return out;
}

// Column names of `table` in `db`, without those in `skip`.
std::vector<std::string> columns_of(Database& db, const std::string& table,
                                    std::initializer_list<std::string_view> skip) {
  auto st = db.prepare("SELECT name FROM pragma_table_info(?1) ORDER BY cid");
  st.bind(1, table);
  std::vector<std::string> out;
  while (st.step()) {
    const std::string name = st.text(0);
    bool skipped = false;
    for (auto s : skip) skipped = skipped || name == s;
    if (!skipped) out.push_back(name);
  }
  return out;
}

bool has_no_tables(Database& db) {
  auto st = db.prepare("SELECT count(*) FROM sqlite_master WHERE type = 'table'");
  st.step();
  return st.integer(0) == 0;
}

// Throws a MergeError naming `path` unless it is a results database of this build's schema.
void check_results_database(Database& db, const std::string& path) {
  int64_t version = 0;
  try {
    auto v = db.prepare("PRAGMA user_version");
    v.step();
    version = v.integer(0);
    v.reset();
    for (const char* table : kRequiredTables) {
      auto st = db.prepare("SELECT 1 FROM sqlite_master WHERE type = 'table' AND name = ?1");
      st.bind(1, table);
      if (!st.step()) {
        throw MergeError(path + " is not a taskphase results database (it has no table '" + table +
                         "')");
      }
    }
  } catch (const SqlError& e) {
    const std::string what = e.what();
    if (what.find("not a database") != std::string::npos) {
      throw MergeError(path + " is not an SQLite database");
    }
    throw MergeError("cannot read " + path + ": " + what);
  }
  if (version != schema_version()) {
    throw MergeError(path + " has schema version " + std::to_string(version) +
                     " but this taskphase reads and writes version " +
                     std::to_string(schema_version()) +
                     "; merge it with the taskphase version that wrote it");
  }
}

void check_input_file(const std::string& path) {
  std::error_code ec;
  const auto st = fs::status(path, ec);
  if (ec || !fs::exists(st)) throw MergeError(path + ": no such file");
  if (!fs::is_regular_file(st)) throw MergeError(path + " is not a regular file");
}

std::unique_ptr<Database> open_input(const std::string& path, int busy_timeout_ms) {
  check_input_file(path);
  std::unique_ptr<Database> db;
  try {
    db = std::make_unique<Database>(path, /*readonly=*/true);
  } catch (const SqlError& e) {
    throw MergeError(std::string(e.what()));
  }
  db->set_busy_timeout(busy_timeout_ms);
  check_results_database(*db, path);
  return db;
}

// Copies one input into the output database; the caller holds the output's transaction.
class InputCopier {
 public:
  InputCopier(Database& src, Database& dst, MergeInputReport& report)
      : src_(src), dst_(dst), report_(report) {}

  void run() {
    map_experiments();
    const auto run_cols = columns_of(dst_, "runs", {"id"});
    auto runs = src_.prepare("SELECT id, " + join(run_cols) + " FROM runs ORDER BY id");
    std::set<int64_t> matched;  // output runs already paired with a run of this input
    while (runs.step()) {
      const int64_t src_id = runs.integer(0);
      std::vector<SqlValue> row;
      for (int i = 0; i < static_cast<int>(run_cols.size()); ++i) {
        SqlValue v = runs.value(i + 1);
        if (run_cols[i] == "experiment" && v.index() == 1) {
          const auto e = experiments_.find(std::get<int64_t>(v));
          if (e == experiments_.end()) {
            throw MergeError("run " + std::to_string(src_id) + " names experiment " +
                             std::to_string(std::get<int64_t>(v)) + ", which does not exist");
          }
          v = e->second;
        }
        row.push_back(std::move(v));
      }
      copy_run(src_id, run_cols, row, matched);
    }
  }

 private:
  void map_experiments() {
    const auto cols = columns_of(dst_, "experiments", {"id"});
    auto sel = src_.prepare("SELECT id, " + join(cols) + " FROM experiments ORDER BY id");
    auto find = dst_.prepare("SELECT id FROM experiments WHERE name = ?1");
    std::string params;
    for (size_t i = 1; i <= cols.size(); ++i) params += (i > 1 ? ", ?" : "?") + std::to_string(i);
    auto ins = dst_.prepare("INSERT INTO experiments(" + join(cols) + ") VALUES (" + params + ")");
    int name_col = -1;
    for (size_t i = 0; i < cols.size(); ++i)
      if (cols[i] == "name") name_col = static_cast<int>(i);
    while (sel.step()) {
      find.bind(1, sel.value(1 + name_col));
      if (find.step()) {
        experiments_[sel.integer(0)] = find.integer(0);
      } else {
        for (size_t i = 0; i < cols.size(); ++i)
          ins.bind(static_cast<int>(i + 1), sel.value(i + 1));
        ins.run();
        experiments_[sel.integer(0)] = dst_.last_insert_id();
        ++report_.experiments_added;
      }
      find.reset();
    }
  }

  void copy_run(int64_t src_id, const std::vector<std::string>& cols,
                const std::vector<SqlValue>& row, std::set<int64_t>& matched) {
    auto value_of = [&](std::string_view name) -> const SqlValue& {
      for (size_t i = 0; i < cols.size(); ++i)
        if (cols[i] == name) return row[i];
      throw MergeError("the runs table has no column '" + std::string(name) + "'");
    };
    std::string where;
    for (const char* c : kIdentity)
      where += std::string(where.empty() ? "" : " AND ") + c + " IS ?";
    auto find = dst_.prepare("SELECT id, status FROM runs WHERE " + where + " ORDER BY id");
    int k = 1;
    for (const char* c : kIdentity) find.bind(k++, value_of(c));
    std::optional<int64_t> dst_id;
    std::string dst_status;
    while (find.step()) {
      if (matched.count(find.integer(0))) continue;
      dst_id = find.integer(0);
      dst_status = find.text(1);
      break;
    }
    find.reset();

    if (!dst_id) {
      std::string params;
      for (size_t i = 1; i <= cols.size(); ++i) params += (i > 1 ? ", ?" : "?") + std::to_string(i);
      auto ins = dst_.prepare("INSERT INTO runs(" + join(cols) + ") VALUES (" + params + ")");
      for (size_t i = 0; i < row.size(); ++i) ins.bind(static_cast<int>(i + 1), row[i]);
      ins.run();
      const int64_t id = dst_.last_insert_id();
      matched.insert(id);
      copy_children(src_id, id);
      ++report_.runs_added;
      return;
    }
    matched.insert(*dst_id);
    if (same_run(src_id, *dst_id, cols, row)) {
      ++report_.runs_unchanged;
      return;
    }
    const std::string src_status = std::get<std::string>(value_of("status"));
    if (dst_status == "finished" && src_status != "finished") {
      // The input is an older snapshot of a run whose end the output already holds.
      ++report_.runs_kept;
      return;
    }
    std::string set;
    for (size_t i = 0; i < cols.size(); ++i) {
      set += (i ? ", " : "") + sql_name(cols[i]) + " = ?" + std::to_string(i + 2);
    }
    auto up = dst_.prepare("UPDATE runs SET " + set + " WHERE id = ?1");
    up.bind(1, *dst_id);
    for (size_t i = 0; i < row.size(); ++i) up.bind(static_cast<int>(i + 2), row[i]);
    up.run();
    for (const ChildTable& t : kChildTables) {
      auto del = dst_.prepare(std::string("DELETE FROM ") + t.name + " WHERE run = ?1");
      del.bind(1, *dst_id).run();
    }
    copy_children(src_id, *dst_id);
    ++report_.runs_updated;
  }

  // True if the output's run `dst_id` holds exactly the input run's row and logged rows.
  bool same_run(int64_t src_id, int64_t dst_id, const std::vector<std::string>& cols,
                const std::vector<SqlValue>& row) {
    auto cur = dst_.prepare("SELECT " + join(cols) + " FROM runs WHERE id = ?1");
    cur.bind(1, dst_id);
    if (!cur.step()) return false;
    for (size_t i = 0; i < cols.size(); ++i)
      if (cur.value(static_cast<int>(i)) != row[i]) return false;
    for (const ChildTable& t : kChildTables) {
      const auto tcols = columns_of(dst_, t.name, {"run", "id"});
      const std::string sql =
          "SELECT " + join(tcols) + " FROM " + t.name + " WHERE run = ?1 ORDER BY " + t.order;
      auto a = src_.prepare(sql);
      auto b = dst_.prepare(sql);
      a.bind(1, src_id);
      b.bind(1, dst_id);
      for (;;) {
        const bool ra = a.step(), rb = b.step();
        if (ra != rb) return false;
        if (!ra) break;
        for (int i = 0; i < static_cast<int>(tcols.size()); ++i)
          if (a.value(i) != b.value(i)) return false;
      }
    }
    return true;
  }

  void copy_children(int64_t src_id, int64_t dst_id) {
    for (const ChildTable& t : kChildTables) {
      const auto tcols = columns_of(dst_, t.name, {"run", "id"});
      auto sel = src_.prepare("SELECT " + join(tcols) + " FROM " + t.name +
                              " WHERE run = ?1 ORDER BY " + t.order);
      std::string params = "?1";
      for (size_t i = 0; i < tcols.size(); ++i) params += ", ?" + std::to_string(i + 2);
      auto ins = dst_.prepare(std::string("INSERT INTO ") + t.name + "(run, " + join(tcols) +
                              ") VALUES (" + params + ")");
      sel.bind(1, src_id);
      while (sel.step()) {
        ins.bind(1, dst_id);
        for (size_t i = 0; i < tcols.size(); ++i)
          ins.bind(static_cast<int>(i + 2), sel.value(static_cast<int>(i)));
        ins.run();
        ++report_.rows;
      }
    }
  }

  Database& src_;
  Database& dst_;
  MergeInputReport& report_;
  std::unordered_map<int64_t, int64_t> experiments_;  // input id -> output id
};

MergeReport merge_existing(Database& out, const std::string& out_path,
                           const std::vector<std::string>& inputs, const MergeOptions& options) {
  MergeReport report;
  std::optional<Transaction> t;
  try {
    t.emplace(out);
  } catch (const SqlError& e) {
    throw MergeError("cannot write " + out_path + ": " + e.what() +
                     " (another process is writing it)");
  }
  try {
    apply_schema(out);
  } catch (const SqlError& e) {
    throw MergeError(out_path + ": " + e.what());
  }
  for (const std::string& path : inputs) {
    auto src = open_input(path, options.busy_timeout_ms);
    MergeInputReport r;
    r.path = path;
    try {
      // One read transaction: a run that a live process is writing is copied as one snapshot.
      src->exec("BEGIN");
      InputCopier(*src, out, r).run();
      src->exec("COMMIT");
    } catch (const SqlError& e) {
      throw MergeError("merging " + path + " into " + out_path + ": " + e.what());
    }
    report.inputs.push_back(r);
  }
  auto n = out.prepare("SELECT count(*) FROM runs");
  n.step();
  report.runs_total = n.integer(0);
  n.reset();
  try {
    t->commit();
  } catch (const SqlError& e) {
    throw MergeError("cannot commit the merge into " + out_path + ": " + e.what());
  }
  return report;
}

}  // namespace

MergeReport merge_databases(const std::string& out, const std::vector<std::string>& inputs,
                            const MergeOptions& options) {
  if (inputs.empty()) throw MergeError("nothing to merge: no input database given");
  // Every input is checked before the output is touched, so a bad one leaves no trace.
  std::error_code ec;
  const bool out_exists = fs::exists(out, ec);
  for (const std::string& path : inputs) {
    open_input(path, options.busy_timeout_ms);
    if (out_exists && fs::equivalent(out, path, ec)) {
      throw MergeError(path + " is the output database itself");
    }
  }
  if (out_exists) {
    if (!fs::is_regular_file(out, ec)) throw MergeError(out + " is not a regular file");
    try {
      Database probe(out, /*readonly=*/true);
      probe.set_busy_timeout(options.busy_timeout_ms);
      bool empty = false;
      try {
        empty = has_no_tables(probe);
      } catch (const SqlError&) {
        empty = false;  // reported by the check below with its reason
      }
      if (!empty) check_results_database(probe, out);
    } catch (const SqlError& e) {
      throw MergeError(std::string(e.what()));
    }
  }
  try {
    std::optional<Database> db;
    try {
      db.emplace(out);
    } catch (const SqlError& e) {
      throw MergeError(std::string(e.what()));
    }
    db->set_busy_timeout(options.busy_timeout_ms);
    return merge_existing(*db, out, inputs, options);
  } catch (...) {
    // The transaction rolled back; a file this merge created must not be left behind either.
    if (!out_exists) {
      for (const char* suffix : {"", "-wal", "-shm", "-journal"}) fs::remove(out + suffix, ec);
    }
    throw;
  }
}

}  // namespace tp::store
