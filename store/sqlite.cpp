// Implementation of the SQLite RAII wrapper.
#include "store/sqlite.h"

#include <cmath>
#include <cstdio>

namespace tp::store {
namespace {

[[noreturn]] void fail(sqlite3* db, const std::string& what) {
  throw SqlError(what + ": " + (db ? sqlite3_errmsg(db) : "out of memory"));
}

// SQLite's message, with the database's file named where the error is the file's (full disk,
// I/O error, read-only file): a run's error must say which database to free space for.
std::string error_text(sqlite3* db, int rc) {
  std::string msg = sqlite3_errmsg(db);
  const int primary = rc & 0xFF;
  if (primary == SQLITE_FULL || primary == SQLITE_IOERR || primary == SQLITE_READONLY ||
      primary == SQLITE_CORRUPT || primary == SQLITE_NOTADB || primary == SQLITE_CANTOPEN ||
      primary == SQLITE_BUSY) {
    const char* file = sqlite3_db_filename(db, "main");
    msg = "database '" + std::string(file && *file ? file : "(in memory)") + "': " + msg;
    if (primary == SQLITE_FULL)
      msg += " (the transaction was rolled back; everything committed before it is kept)";
    if (primary == SQLITE_BUSY)
      msg +=
          " (another connection held its write lock longer than the busy timeout: an open "
          "transaction elsewhere, or a checkpoint far larger than usual being written)";
  }
  return msg;
}

}  // namespace

Database::Database(const std::string& path, bool readonly) : path_(path) {
  const int flags = readonly ? SQLITE_OPEN_READONLY : (SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE);
  if (sqlite3_open_v2(path.c_str(), &db_, flags | SQLITE_OPEN_FULLMUTEX, nullptr) != SQLITE_OK) {
    std::string msg = "cannot open database '" + path + "'";
    msg += std::string(": ") + (db_ ? sqlite3_errmsg(db_) : "out of memory");
    sqlite3_close(db_);
    db_ = nullptr;
    throw SqlError(msg);
  }
  sqlite3_extended_result_codes(db_, 1);
  set_busy_timeout(kBusyTimeoutMs);
  if (readonly &&
      (sqlite3_exec(db_, "SELECT count(*) FROM sqlite_schema", nullptr, nullptr, nullptr) & 0xFF) ==
          SQLITE_CANTOPEN) {
    // A WAL database on a read-only file system (an archive, a read-only share): its -shm file
    // cannot be made, so SQLite cannot read it as usual. Nothing can be writing it there, so it
    // is opened as immutable.
    sqlite3_close(db_);
    db_ = nullptr;
    std::string uri = "file:";
    for (const char c : path) {
      if (c == '?' || c == '#' || c == '%') {
        char hex[4];
        std::snprintf(hex, sizeof hex, "%%%02X", static_cast<unsigned char>(c));
        uri += hex;
      } else {
        uri += c;
      }
    }
    uri += "?immutable=1";
    if (sqlite3_open_v2(uri.c_str(), &db_,
                        SQLITE_OPEN_READONLY | SQLITE_OPEN_URI | SQLITE_OPEN_FULLMUTEX,
                        nullptr) != SQLITE_OK) {
      const std::string msg =
          "cannot open database '" + path + "': " + (db_ ? sqlite3_errmsg(db_) : "out of memory");
      sqlite3_close(db_);
      db_ = nullptr;
      throw SqlError(msg);
    }
    sqlite3_extended_result_codes(db_, 1);
  }
  // SQLite opens a file it may not write read-only without saying so; a writer must know now,
  // not at its first commit.
  if (!readonly && sqlite3_db_readonly(db_, "main") == 1) {
    sqlite3_close(db_);
    db_ = nullptr;
    throw SqlError("cannot write database '" + path +
                   "': the file or its file system is read-only (it can still be read, e.g. with "
                   "taskphase sql)");
  }
  if (!readonly) {
    // Two processes opening a new database at once: the one that does not get to switch it to
    // WAL is told SQLITE_BUSY at once, without SQLite's busy handler (measured: 2 in 30 paired
    // opens). It waits and tries again, as the handler would, until the busy timeout.
    for (int waited_ms = 0;; waited_ms += 10) {
      const int rc = sqlite3_exec(db_, "PRAGMA journal_mode=WAL", nullptr, nullptr, nullptr);
      if ((rc & 0xFF) != SQLITE_BUSY || waited_ms >= kBusyTimeoutMs) {
        if (rc != SQLITE_OK) {
          const std::string msg = error_text(db_, rc);
          sqlite3_close(db_);
          db_ = nullptr;
          throw SqlError(msg);
        }
        break;
      }
      sqlite3_sleep(10);
    }
    // In WAL mode NORMAL keeps the database consistent and every committed transaction survives
    // a crash of the process (SIGKILL included); only a power loss may drop the last commits.
    // FULL would fsync on every logged iteration.
    exec("PRAGMA synchronous=NORMAL");
  }
  exec("PRAGMA foreign_keys=ON");
}

void Database::set_busy_timeout(int ms) {
  sqlite3_busy_timeout(db_, ms);
}

Database::~Database() {
  if (db_) sqlite3_close_v2(db_);
}

void Database::exec(const std::string& sql) {
  char* err = nullptr;
  const int rc = sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &err);
  if (rc != SQLITE_OK) {
    std::string msg = err ? err : sqlite3_errmsg(db_);
    sqlite3_free(err);
    const int primary = rc & 0xFF;
    if (primary == SQLITE_FULL || primary == SQLITE_IOERR || primary == SQLITE_READONLY ||
        primary == SQLITE_CANTOPEN || primary == SQLITE_BUSY)
      msg = error_text(db_, rc);
    throw SqlError(msg);
  }
}

std::vector<std::string> Database::split(const std::string& sql) {
  std::vector<std::string> out;
  const char* tail = sql.c_str();
  while (tail && *tail) {
    sqlite3_stmt* st = nullptr;
    const char* next = nullptr;
    if (sqlite3_prepare_v2(db_, tail, -1, &st, &next) != SQLITE_OK)
      throw SqlError(sqlite3_errmsg(db_));
    if (st) out.emplace_back(tail, static_cast<size_t>(next - tail));
    sqlite3_finalize(st);
    tail = next;
  }
  return out;
}

Statement Database::prepare(std::string_view sql) {
  return Statement(db_, sql);
}

Statement::Statement(sqlite3* db, std::string_view sql) : db_(db) {
  const char* tail = nullptr;
  if (sqlite3_prepare_v2(db, sql.data(), static_cast<int>(sql.size()), &st_, &tail) != SQLITE_OK) {
    throw SqlError(sqlite3_errmsg(db));
  }
  if (!st_) throw SqlError("empty SQL statement");
  // Refuse trailing statements: they would be silently ignored.
  while (tail && *tail &&
         (*tail == ' ' || *tail == '\n' || *tail == '\t' || *tail == '\r' || *tail == ';')) {
    ++tail;
  }
  if (tail && *tail) {
    sqlite3_finalize(st_);
    st_ = nullptr;
    throw SqlError("only one SQL statement is allowed here (extra text: '" +
                   std::string(tail).substr(0, 40) + "')");
  }
}

Statement::~Statement() {
  if (st_) sqlite3_finalize(st_);
}

Statement& Statement::bind(int i, const SqlValue& v) {
  int rc = SQLITE_OK;
  switch (v.index()) {
    case 0:
      rc = sqlite3_bind_null(st_, i);
      break;
    case 1:
      rc = sqlite3_bind_int64(st_, i, std::get<int64_t>(v));
      break;
    case 2:
      rc = sqlite3_bind_double(st_, i, std::get<double>(v));
      break;
    case 3: {
      const auto& s = std::get<std::string>(v);
      rc = sqlite3_bind_text(st_, i, s.data(), static_cast<int>(s.size()), SQLITE_TRANSIENT);
      break;
    }
    default: {
      const auto& b = std::get<Blob>(v).bytes;
      rc = sqlite3_bind_blob64(st_, i, b.data(), b.size(), SQLITE_TRANSIENT);
    }
  }
  if (rc == SQLITE_RANGE) {
    throw SqlError("parameter " + std::to_string(i) + " out of range: the statement takes " +
                   std::to_string(parameter_count()) + " parameter(s)");
  }
  if (rc != SQLITE_OK) fail(db_, "binding parameter " + std::to_string(i));
  return *this;
}

bool Statement::step() {
  const int rc = sqlite3_step(st_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  const std::string msg = error_text(db_, sqlite3_extended_errcode(db_));
  sqlite3_reset(st_);
  throw SqlError(msg);
}

void Statement::run() {
  while (step()) {
  }
  reset();
}

void Statement::reset() {
  sqlite3_reset(st_);
  sqlite3_clear_bindings(st_);
}

std::string Statement::column_name(int i) const {
  const char* n = sqlite3_column_name(st_, i);
  return n ? n : "";
}

std::string Statement::text(int i) const {
  const auto* p = reinterpret_cast<const char*>(sqlite3_column_text(st_, i));
  return p ? std::string(p, static_cast<size_t>(sqlite3_column_bytes(st_, i))) : std::string();
}

SqlValue Statement::value(int i) const {
  switch (sqlite3_column_type(st_, i)) {
    case SQLITE_INTEGER:
      return sqlite3_column_int64(st_, i);
    case SQLITE_FLOAT:
      return sqlite3_column_double(st_, i);
    case SQLITE_TEXT:
      return text(i);
    case SQLITE_BLOB: {
      const auto* p = static_cast<const char*>(sqlite3_column_blob(st_, i));
      return Blob{std::string(p ? p : "", static_cast<size_t>(sqlite3_column_bytes(st_, i)))};
    }
    default:
      return std::monostate{};
  }
}

Transaction::Transaction(Database& db) : db_(db) {
  db_.exec("BEGIN IMMEDIATE");
}

Transaction::~Transaction() {
  if (!done_) {
    try {
      db_.exec("ROLLBACK");
    } catch (const SqlError&) {
      // The transaction was already rolled back by SQLite (e.g. after an I/O error).
    }
  }
}

void Transaction::commit() {
  db_.exec("COMMIT");
  done_ = true;
}

ResultSet fetch_all(Statement& st) {
  ResultSet rs;
  for (int i = 0; i < st.columns(); ++i) rs.columns.push_back(st.column_name(i));
  while (st.step()) {
    std::vector<SqlValue> row;
    row.reserve(rs.columns.size());
    for (int i = 0; i < st.columns(); ++i) row.push_back(st.value(i));
    rs.rows.push_back(std::move(row));
  }
  st.reset();
  return rs;
}

std::string to_text(const SqlValue& v, const char* null_text) {
  switch (v.index()) {
    case 0:
      return null_text;
    case 1:
      return std::to_string(std::get<int64_t>(v));
    case 2: {
      const double d = std::get<double>(v);
      char buf[64];
      std::snprintf(buf, sizeof buf, "%.10g", d);
      return buf;
    }
    case 3:
      return std::get<std::string>(v);
    default:
      return "<blob " + std::to_string(std::get<Blob>(v).bytes.size()) + " bytes>";
  }
}

}  // namespace tp::store
