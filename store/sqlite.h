// Thin RAII wrapper over SQLite: connections, prepared statements with bound parameters,
// transactions.
#pragma once

#include <sqlite3.h>

#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

namespace tp::store {

// Every SQLite failure; the message is SQLite's own (sqlite3_errmsg), prefixed with what was tried.
struct SqlError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// One SQL value as read from or bound to a statement. Blobs are kept as bytes in a string.
struct Blob {
  std::string bytes;
  friend bool operator==(const Blob&, const Blob&) = default;
};
using SqlValue = std::variant<std::monostate, int64_t, double, std::string, Blob>;

class Statement;

// An open connection. Opening sets WAL journalling, the busy timeout below and foreign keys on.
class Database {
 public:
  // How long a statement waits for another connection's write lock before it fails. Several
  // runs may share one database, and one of them writing a checkpoint of an off-policy learner
  // (its replay buffer: hundreds of MB) on a loaded machine holds the lock for tens of seconds;
  // waiting is better than a run that dies with its work since the last checkpoint.
  static constexpr int kBusyTimeoutMs = 600000;

  explicit Database(const std::string& path, bool readonly = false);
  void set_busy_timeout(int ms);
  ~Database();
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;

  // Runs one or more statements without parameters (schema, PRAGMAs, BEGIN/COMMIT).
  void exec(const std::string& sql);
  // Splits SQL text into its statements (checked by SQLite's parser; comments-only parts dropped).
  std::vector<std::string> split(const std::string& sql);
  Statement prepare(std::string_view sql);
  int64_t last_insert_id() const { return sqlite3_last_insert_rowid(db_); }
  int changes() const { return sqlite3_changes(db_); }
  const std::string& path() const { return path_; }
  sqlite3* handle() const { return db_; }

 private:
  sqlite3* db_ = nullptr;
  std::string path_;
};

// A prepared statement. bind() indices start at 1 as in SQLite; step() returns true while a row
// is available.
class Statement {
 public:
  Statement(sqlite3* db, std::string_view sql);
  ~Statement();
  Statement(Statement&& o) noexcept : db_(o.db_), st_(o.st_) { o.st_ = nullptr; }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  Statement& bind(int i, const SqlValue& v);
  Statement& bind(int i, std::nullptr_t) { return bind(i, SqlValue{}); }
  Statement& bind(int i, int64_t v) { return bind(i, SqlValue{v}); }
  Statement& bind(int i, int v) { return bind(i, SqlValue{int64_t{v}}); }
  Statement& bind(int i, double v) { return bind(i, SqlValue{v}); }
  Statement& bind(int i, const std::string& v) { return bind(i, SqlValue{v}); }
  Statement& bind(int i, const char* v) { return bind(i, SqlValue{std::string(v)}); }
  int parameter_count() const { return sqlite3_bind_parameter_count(st_); }
  // Name of parameter i with its prefix (":run"), or "" for a plain "?".
  std::string parameter_name(int i) const {
    const char* n = sqlite3_bind_parameter_name(st_, i);
    return n ? n : "";
  }

  bool step();
  // Runs to completion (for statements that return no rows).
  void run();
  void reset();

  int columns() const { return sqlite3_column_count(st_); }
  std::string column_name(int i) const;
  SqlValue value(int i) const;
  bool is_null(int i) const { return sqlite3_column_type(st_, i) == SQLITE_NULL; }
  int64_t integer(int i) const { return sqlite3_column_int64(st_, i); }
  double real(int i) const { return sqlite3_column_double(st_, i); }
  std::string text(int i) const;
  // True for statements that do not modify the database (used to refuse writes where needed).
  bool readonly() const { return sqlite3_stmt_readonly(st_) != 0; }

 private:
  sqlite3* db_;
  sqlite3_stmt* st_ = nullptr;
};

// BEGIN IMMEDIATE ... COMMIT, rolled back if destroyed without commit(). IMMEDIATE takes the write
// lock up front so two writer processes wait on the busy timeout instead of failing to upgrade.
class Transaction {
 public:
  explicit Transaction(Database& db);
  ~Transaction();
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  void commit();

 private:
  Database& db_;
  bool done_ = false;
};

// Reads every row of a statement as a vector of values (tests, the `sql` command).
struct ResultSet {
  std::vector<std::string> columns;
  std::vector<std::vector<SqlValue>> rows;
};
ResultSet fetch_all(Statement& st);

// Text form of a value: NULL -> "NULL" (or `null_text`), reals with up to 10 significant digits.
std::string to_text(const SqlValue& v, const char* null_text = "NULL");

}  // namespace tp::store
