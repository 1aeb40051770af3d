// `taskphase sql DB "query"`: runs SQL on a results database and prints a table, CSV or JSON.
#include <sqlite3.h>
#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "core/json.h"
#include "shell/commands.h"
#include "store/sqlite.h"

namespace tp::shell {
namespace {

using store::SqlValue;

enum class Format { table, csv, json };

std::string csv_field(const SqlValue& v) {
  if (v.index() == 0) return "";
  std::string s = store::to_text(v);
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) out += (c == '"') ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

std::string json_string(const std::string& s) {
  return json_quote(s);
}

std::string json_value(const SqlValue& v) {
  switch (v.index()) {
    case 0:
      return "null";
    case 1:
      return std::to_string(std::get<int64_t>(v));
    case 2: {
      char buf[64];
      std::snprintf(buf, sizeof buf, "%.17g", std::get<double>(v));
      const std::string s = buf;
      // JSON has no inf/nan.
      return s.find_first_of("in") != std::string::npos ? "null" : s;
    }
    case 3:
      return json_string(std::get<std::string>(v));
    default:
      return json_string(store::to_text(v));
  }
}

size_t display_width(const std::string& s) {
  size_t n = 0;
  for (unsigned char c : s) n += (c & 0xC0) != 0x80;  // count UTF-8 code points
  return n;
}

void print_table(const store::ResultSet& rs) {
  std::vector<size_t> width(rs.columns.size());
  std::vector<bool> numeric(rs.columns.size(), true);
  for (size_t c = 0; c < rs.columns.size(); ++c) width[c] = display_width(rs.columns[c]);
  std::vector<std::vector<std::string>> cells;
  for (const auto& row : rs.rows) {
    std::vector<std::string> line;
    for (size_t c = 0; c < row.size(); ++c) {
      line.push_back(store::to_text(row[c], ""));
      if (row[c].index() >= 3) numeric[c] = false;
      width[c] = std::max(width[c], display_width(line.back()));
    }
    cells.push_back(std::move(line));
  }
  auto emit = [&](const std::vector<std::string>& line, bool header) {
    std::string out;
    for (size_t c = 0; c < line.size(); ++c) {
      const std::string pad(width[c] - display_width(line[c]), ' ');
      if (c) out += "  ";
      out += (numeric[c] && !header) ? pad + line[c] : line[c] + (c + 1 < line.size() ? pad : "");
    }
    out.erase(out.find_last_not_of(' ') + 1);
    std::printf("%s\n", out.c_str());
  };
  emit(rs.columns, true);
  std::string rule;
  for (size_t c = 0; c < width.size(); ++c) rule += (c ? "  " : "") + std::string(width[c], '-');
  std::printf("%s\n", rule.c_str());
  for (const auto& line : cells) emit(line, false);
  std::printf("(%zu row%s)\n", rs.rows.size(), rs.rows.size() == 1 ? "" : "s");
}

void print_csv(const store::ResultSet& rs) {
  std::string out;
  for (size_t c = 0; c < rs.columns.size(); ++c) {
    out += (c ? "," : "") + csv_field(SqlValue{rs.columns[c]});
  }
  std::printf("%s\n", out.c_str());
  for (const auto& row : rs.rows) {
    out.clear();
    for (size_t c = 0; c < row.size(); ++c) out += (c ? "," : "") + csv_field(row[c]);
    std::printf("%s\n", out.c_str());
  }
}

void print_json(const store::ResultSet& rs) {
  std::printf("[");
  for (size_t r = 0; r < rs.rows.size(); ++r) {
    std::string out = r ? ",\n {" : "{";
    for (size_t c = 0; c < rs.columns.size(); ++c) {
      out += (c ? ", " : "") + json_string(rs.columns[c]) + ": " + json_value(rs.rows[r][c]);
    }
    std::printf("%s}", out.c_str());
  }
  std::printf("]\n");
}

SqlValue parse_parameter(const std::string& s) {
  if (s == "NULL") return SqlValue{};
  char* end = nullptr;
  errno = 0;
  const long long i = std::strtoll(s.c_str(), &end, 10);
  if (!s.empty() && *end == '\0' && errno == 0) return SqlValue{int64_t{i}};
  const double d = std::strtod(s.c_str(), &end);
  if (!s.empty() && *end == '\0') return SqlValue{d};
  return SqlValue{s};
}

// The error for a statement that would change the database when --write was not given.
store::SqlError write_refused(const std::string& db_path, const std::string& statement) {
  const size_t first = std::min(statement.find_first_not_of(" \t\r\n"), statement.size());
  std::string text = statement.substr(first, 60);
  for (char& c : text) c = (c == '\n' || c == '\r' || c == '\t') ? ' ' : c;
  return store::SqlError("'" + text + (statement.size() - first > 60 ? "...'" : "'") +
                         " would modify " + db_path +
                         ", which is opened read-only; give --write to allow changes");
}

// The command line: options, DB, the query (or -f FILE) and its parameters.
struct SqlArgs {
  Format format = Format::table;
  bool write = false;
  std::string db_path, query;
  // Named parameters (:name, @name, $name) take name=value arguments, the others take the
  // remaining arguments in order across all statements.
  std::vector<std::pair<std::string, std::string>> named;
  std::vector<std::string> positional;
};

// Reads the arguments into `out`; on a usage error prints it and returns false.
bool parse_sql_args(int argc, char** argv, SqlArgs& out) {
  std::string file;
  std::vector<std::string> params;
  bool have_query = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--csv") {
      out.format = Format::csv;
    } else if (a == "--json") {
      out.format = Format::json;
    } else if (a == "--write") {
      out.write = true;
    } else if (a == "-f" || a == "--file") {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "taskphase sql: %s needs a file name\n", a.c_str());
        return false;
      }
      file = argv[++i];
    } else if (a.size() > 1 && a[0] == '-' && !(a[1] >= '0' && a[1] <= '9')) {
      std::fprintf(stderr, "taskphase sql: unknown option '%s' (see taskphase sql --help)\n",
                   a.c_str());
      return false;
    } else if (out.db_path.empty()) {
      out.db_path = a;
    } else if (file.empty() && !have_query) {
      out.query = a;
      have_query = true;
    } else {
      params.push_back(a);
    }
  }
  if (!file.empty()) {
    std::ifstream in(file);
    if (!in) {
      std::fprintf(stderr, "taskphase sql: cannot read query file '%s'\n", file.c_str());
      return false;
    }
    std::stringstream ss;
    ss << in.rdbuf();
    out.query = ss.str();
    have_query = true;
  }
  if (out.db_path.empty() || !have_query) {
    std::fprintf(stderr, "taskphase sql: usage: taskphase sql DB \"SELECT ...\" [params...]\n");
    return false;
  }
  struct stat sb;
  if (stat(out.db_path.c_str(), &sb) != 0) {
    std::fprintf(stderr, "taskphase sql: no database file '%s'\n", out.db_path.c_str());
    return false;
  }
  for (const auto& p : params) {
    const auto eq = p.find('=');
    if (eq != std::string::npos && eq > 0) {
      out.named.emplace_back(p.substr(0, eq), p.substr(eq + 1));
    } else {
      out.positional.push_back(p);
    }
  }
  return true;
}

// Read-only unless asked: the command is mostly used to read results, and a pasted or mistyped
// statement must not be able to destroy weeks of runs. A database we may not write (a shared
// results file, a read-only mount) is still readable with --write.
std::unique_ptr<store::Database> open_database(const std::string& path, bool write) {
  if (write) {
    try {
      return std::make_unique<store::Database>(path);
    } catch (const store::SqlError&) {
    }
  }
  return std::make_unique<store::Database>(path, true);
}

// Refuses a writing statement before anything runs, so a rejected script has printed nothing. A
// statement that does not prepare yet (it names a database a preceding ATTACH adds) is checked
// when it runs.
void refuse_writes(store::Database& db, const std::string& path,
                   const std::vector<std::string>& statements) {
  for (const std::string& text : statements) {
    std::optional<store::Statement> st;
    try {
      st.emplace(db.prepare(text));
    } catch (const store::SqlError&) {
      return;
    }
    if (!st->readonly()) throw write_refused(path, text);
  }
}

// Binds every parameter of `st`: named ones by name, the others from `positional` onwards from
// `next_positional` (advanced past those used).
void bind_parameters(store::Statement& st, const SqlArgs& args, size_t& next_positional) {
  for (int p = 1; p <= st.parameter_count(); ++p) {
    const std::string name = st.parameter_name(p);
    if (name.size() > 1 && name[0] != '?') {
      bool found = false;
      for (const auto& [k, v] : args.named) {
        if (k == name.substr(1)) {
          st.bind(p, parse_parameter(v));
          found = true;
        }
      }
      if (!found)
        throw store::SqlError("no value for parameter " + name + " (give " + name.substr(1) +
                              "=VALUE)");
    } else {
      if (next_positional >= args.positional.size()) {
        throw store::SqlError("the query takes more parameters than were given (" +
                              std::to_string(args.positional.size()) + ")");
      }
      st.bind(p, parse_parameter(args.positional[next_positional++]));
    }
  }
}

void print_result(const store::ResultSet& rs, Format format) {
  switch (format) {
    case Format::table:
      print_table(rs);
      break;
    case Format::csv:
      print_csv(rs);
      break;
    case Format::json:
      print_json(rs);
      break;
  }
}

// Runs every statement of the query in order, printing each result.
void run_statements(const SqlArgs& args) {
  std::unique_ptr<store::Database> handle = open_database(args.db_path, args.write);
  store::Database& db = *handle;
  const auto statements = db.split(args.query);
  if (statements.empty()) throw store::SqlError("the query is empty");
  if (!args.write) refuse_writes(db, args.db_path, statements);
  size_t next_positional = 0;
  for (const std::string& text : statements) {
    store::Statement st = db.prepare(text);
    if (!args.write && !st.readonly()) throw write_refused(args.db_path, text);
    bind_parameters(st, args, next_positional);
    const store::ResultSet rs = store::fetch_all(st);
    if (rs.columns.empty()) continue;  // a statement without result columns
    print_result(rs, args.format);
  }
  if (next_positional < args.positional.size()) {
    throw store::SqlError("the query takes " + std::to_string(next_positional) +
                          " positional parameter(s) but " + std::to_string(args.positional.size()) +
                          " were given");
  }
}

int sql_main(int argc, char** argv) {
  SqlArgs args;
  if (!parse_sql_args(argc, argv, args)) return 2;
  try {
    run_statements(args);
  } catch (const store::SqlError& e) {
    std::fflush(stdout);
    std::string msg = e.what();
    // SQLite's own refusal (a PRAGMA it reports as read-only, a read-only file) does not say how
    // to get past it.
    if (!args.write && msg.find("readonly database") != std::string::npos) {
      msg += " (taskphase sql opens databases read-only; give --write to allow changes)";
    }
    std::fprintf(stderr, "taskphase sql: %s\n", msg.c_str());
    return 1;
  }
  return 0;
}

}  // namespace

extern const Command command_sql{
    "sql", "[--csv | --json] [--write] DB (QUERY | -f FILE.sql) [params...]",
    "run SQL on a results database and print the result",
    "Runs QUERY (one or more SQL statements) on the SQLite database DB and prints each result\n"
    "as an aligned table (numbers right-aligned, NULL blank, a row count at the end).\n"
    "DB is opened read-only: a statement that would change it is refused before anything\n"
    "runs, unless --write is given.\n\n"
    "options:\n"
    "  --csv         print CSV (RFC 4180 quoting, header line, NULL as an empty field)\n"
    "  --json        print a JSON array of objects per statement (NULL/NaN/inf as null)\n"
    "  -f FILE.sql   read the query from a file, e.g. data/sql/queries/*.sql\n"
    "  --write       open DB for writing (INSERT, UPDATE, DELETE, DROP, PRAGMA settings...)\n\n"
    "parameters: name=value binds :name (also @name, $name); other arguments bind ? and ?N in\n"
    "order. Values that read as integers or reals are bound as numbers, NULL as NULL, anything\n"
    "else as text.\n\n"
    "exit status: 0 on success, 1 if SQLite rejects the query (its message is printed) or it\n"
    "would write without --write,\n"
    "2 for bad arguments or a missing database file.\n"
    "useful views: v_runs, v_latest_metrics, v_curve, v_phase_summary, v_episode_stats.\n",
    sql_main};

}  // namespace tp::shell
