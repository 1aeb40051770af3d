// The REPL driven through a pseudo-terminal, as a user at a keyboard would drive it.
#include <gtest/gtest.h>
#include <poll.h>
#include <pty.h>
#include <signal.h>
#include <sys/wait.h>
#include <termios.h>
#include <unistd.h>

#include <chrono>
#include <string>

#include "tests/shell/run_process.h"

namespace tp::test {
namespace {

class PtySession {
 public:
  explicit PtySession(const TempDir& dir, const std::vector<std::string>& args = {"repl"}) {
    history_ = dir.file("history");
    pid_ = forkpty(&fd_, nullptr, nullptr, nullptr);
    if (pid_ == 0) {
      setenv("TP_HISTORY", history_.c_str(), 1);
      setenv("TERM", "dumb", 1);
      std::vector<std::string> argv{taskphase_bin()};
      argv.insert(argv.end(), args.begin(), args.end());
      std::vector<char*> a;
      for (auto& s : argv) a.push_back(s.data());
      a.push_back(nullptr);
      execv(a[0], a.data());
      _exit(127);
    }
  }
  ~PtySession() {
    if (pid_ > 0) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
    if (fd_ >= 0) close(fd_);
  }

  // Types `s` once the line editor is reading: keys typed before it switches the terminal out of
  // canonical mode would be cooked by the kernel (a ^D would become a bare end-of-file).
  void send(const std::string& s) {
    wait_for_editor();
    ASSERT_EQ(write(fd_, s.data(), s.size()), static_cast<ssize_t>(s.size()));
  }
  // Sends bytes immediately, e.g. ^C while a command runs.
  void send_now(const std::string& s) {
    ASSERT_EQ(write(fd_, s.data(), s.size()), static_cast<ssize_t>(s.size()));
  }

  void wait_for_editor(double timeout_s = 10) {
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    termios t{};
    while (std::chrono::steady_clock::now() < deadline) {
      if (tcgetattr(fd_, &t) == 0 && !(t.c_lflag & ICANON)) return;
      usleep(2000);
    }
  }

  // Reads until `marker` appears in the output since the last call and returns that output, up to
  // and including the marker. On timeout the test fails, and what arrived (which lacks the
  // marker) is returned, so no check on it can pass by accident.
  std::string read_until(const std::string& marker, double timeout_s = 10) {
    if (!read_for(marker, timeout_s)) {
      ADD_FAILURE() << "timeout waiting for '" << marker << "'; the REPL printed: " << buffer_;
      std::string out = buffer_;
      buffer_.clear();
      return out;
    }
    const auto end = buffer_.find(marker) + marker.size();
    std::string out = buffer_.substr(0, end);
    buffer_.erase(0, end);
    return out;
  }

  // Reads whatever arrives for `seconds` and drops it (the child must never block on a full pty).
  void drain(double seconds) {
    read_for("", seconds, true);
    buffer_.clear();
  }

  // Waits for the process to exit; returns its exit code (-1 on timeout or signal).
  int wait_exit(double timeout_s = 10) {
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    int status = 0;
    while (std::chrono::steady_clock::now() < deadline) {
      drain(0.05);
      if (waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
      }
    }
    return -1;
  }

  pid_t pid() const { return pid_; }
  const std::string& history() const { return history_; }

 private:
  // Reads into buffer_ until it holds `marker` (true) or `timeout_s` passes (false); with
  // `until_timeout` it keeps reading to the end of the time whatever arrives.
  bool read_for(const std::string& marker, double timeout_s, bool until_timeout = false) {
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    for (;;) {
      if (!until_timeout && buffer_.find(marker) != std::string::npos) return true;
      if (std::chrono::steady_clock::now() >= deadline) return false;
      pollfd p{fd_, POLLIN, 0};
      if (poll(&p, 1, 20) > 0) {
        char buf[4096];
        const ssize_t n = read(fd_, buf, sizeof buf);
        if (n <= 0) return !until_timeout && buffer_.find(marker) != std::string::npos;
        buffer_.append(buf, static_cast<size_t>(n));
      }
    }
  }

  pid_t pid_ = -1;
  int fd_ = -1;
  std::string buffer_, history_;
};

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

TEST(Repl, ExpressionsAutoPrint) {
  TempDir dir;
  PtySession s(dir);
  EXPECT_TRUE(contains(s.read_until("> "), "taskphase"));
  s.send("1 + 2\r");
  EXPECT_TRUE(contains(s.read_until("> "), "\n3\r\n"));
  s.send("{1, 2, name = 'x', nested = {a = true}}\r");
  EXPECT_TRUE(contains(s.read_until("> "), "{1, 2, name = \"x\", nested = {a = true}}"));
  s.send("x = 5\r");  // a statement prints nothing
  const std::string quiet = s.read_until("> ");
  EXPECT_FALSE(contains(quiet.substr(quiet.find('\n') + 1), "5")) << quiet;
  s.send("x * 2, 'two'\r");
  EXPECT_TRUE(contains(s.read_until("> "), "10\t\"two\""));
  s.send("\x04");
  EXPECT_EQ(s.wait_exit(), 0);
}

TEST(Repl, TabCompletesNestedNames) {
  TempDir dir;
  PtySession s(dir);
  s.read_until("> ");
  // "taskphase.sto" completes to "taskphase.store", then ".op" to "taskphase.store.open".
  s.send("type(taskphase.sto\t");
  s.send(".op\t) .. '-completed'\r");
  const std::string out = s.read_until("-completed\"");
  EXPECT_TRUE(contains(out, "\"function-completed\"")) << out;
  s.read_until("> ");
  s.send("\x04");
  EXPECT_EQ(s.wait_exit(), 0);
}

TEST(Repl, UnfinishedBlockContinuesOnTheNextLine) {
  TempDir dir;
  PtySession s(dir);
  s.read_until("> ");
  s.send("for i = 1, 3 do\r");
  EXPECT_TRUE(contains(s.read_until(">> "), "for i = 1, 3 do"));
  s.send("  io.write(i * 10, ' ')\r");
  s.read_until(">> ");
  s.send("end\r");
  EXPECT_TRUE(contains(s.read_until("> "), "10 20 30"));
  s.send("\x04");
  EXPECT_EQ(s.wait_exit(), 0);
}

TEST(Repl, ErrorsDoNotEndTheSession) {
  TempDir dir;
  PtySession s(dir);
  s.read_until("> ");
  s.send("error('boom')\r");
  std::string out = s.read_until("in main chunk");
  EXPECT_TRUE(contains(out, "stdin:1: boom")) << out;
  EXPECT_TRUE(contains(out, "stack traceback")) << out;
  s.read_until("> ");
  s.send("local = 3\r");  // a syntax error
  out = s.read_until("near '='");
  EXPECT_TRUE(contains(out, "stdin:1: <name> expected near '='")) << out;
  s.read_until("> ");
  s.send("taskphase.progress{total = 1, bogus = 1}\r");  // an error from a C++ binding
  out = s.read_until("in main chunk");
  EXPECT_TRUE(contains(out, "stdin:1: unknown config key 'bogus'")) << out;
  s.read_until("> ");
  s.send("40 + 2\r");
  out = s.read_until("42\r\n");
  EXPECT_TRUE(contains(out, "42")) << out;
  s.send("\x04");
  EXPECT_EQ(s.wait_exit(), 0);
}

TEST(Repl, CtrlCInterruptsARunningCommand) {
  TempDir dir;
  PtySession s(dir);
  s.read_until("> ");
  s.send("while true do end\r");
  s.read_until("while true do end");
  usleep(200000);
  s.send_now("\x03");  // the terminal turns ^C into SIGINT for the foreground process
  EXPECT_TRUE(contains(s.read_until("> "), "interrupted"));
  s.send("'still here'\r");
  EXPECT_TRUE(contains(s.read_until("> "), "\"still here\""));
  s.send("\x04");
  EXPECT_EQ(s.wait_exit(), 0);
}

TEST(Repl, HistoryPersistsBetweenSessions) {
  TempDir dir;
  {
    PtySession s(dir);
    s.read_until("> ");
    s.send("remembered = 1\r");
    s.read_until("> ");
    s.send("\x04");
    EXPECT_EQ(s.wait_exit(), 0);
    EXPECT_TRUE(contains(read_file(s.history()), "remembered")) << read_file(s.history());
  }
  PtySession s(dir);
  s.read_until("> ");
  s.send("\x10\r");  // Ctrl-P recalls the previous session's line
  s.send("remembered + 41\r");
  // Only a recalled and re-run "remembered = 1" makes the global a number in this new session.
  const std::string out = s.read_until("42\r\n");
  EXPECT_TRUE(contains(out, "remembered = 1")) << out;
  EXPECT_FALSE(contains(out, "nil value")) << out;
  s.read_until("> ");
  s.send("\x04");
  EXPECT_EQ(s.wait_exit(), 0);
}

TEST(Repl, DashIRunsAScriptThenKeepsItsGlobals) {
  TempDir dir;
  const auto script = dir.write("init.lua", "answer = arg.n * 2\n");
  PtySession s(dir, {"-i", script, "n=21"});
  s.read_until("> ");
  s.send("answer\r");
  // The value, printed on the line after the echoed input.
  const std::string out = s.read_until("42\r\n");
  EXPECT_TRUE(contains(out, "answer\r\n42\r\n")) << out;
  s.send("\x04");
  EXPECT_EQ(s.wait_exit(), 0);
}

TEST(Repl, PlainInputWithoutATerminal) {
  TempDir dir;
  const auto r =
      run_taskphase(dir, {"repl"}, "1 + 1\nfor i = 1, 2 do\nprint(i)\nend\nerror('x')\n'after'\n");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, "2\n1\n2\n\"after\"\n");
  EXPECT_TRUE(contains(r.err, "stdin:1: x")) << r.err;
}

}  // namespace
}  // namespace tp::test
