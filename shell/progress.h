// Progress reporting for every long job: a live bar on a terminal, plain periodic lines otherwise.
#pragma once

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <string>

namespace tp::shell {

// How a Progress shows itself. `automatic` picks `bar` when the stream is a terminal and `lines`
// otherwise; the environment variable TP_PROGRESS (bar|lines|off) overrides `automatic`.
enum class ProgressMode { automatic, bar, lines, off };

struct ProgressOptions {
  int64_t total = 0;  // > 0
  std::string label = "progress";
  ProgressMode mode = ProgressMode::automatic;
  double line_every_s = 10.0;    // lines mode: at least this often ...
  double line_every_pct = 10.0;  // ... and at every multiple of this percentage
  FILE* stream = stderr;
};

// One progress display. Typical use: Progress p({.total = n, .label = "train"}); then
// p.update(done) as work completes and p.finish() at the end (the destructor finishes too).
class Progress {
 public:
  using Clock = std::chrono::steady_clock;

  explicit Progress(ProgressOptions options);
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  // `done` is absolute (not an increment), clamped to [0, total]; `extra` is shown after the
  // numbers (e.g. "return 12.3"). The first call's count is the start: rate and ETA count from it.
  void update(int64_t done, const std::string& extra = "");
  // Prints the final state once (a full bar or a last line with the total time).
  void finish(const std::string& extra = "");

  int64_t done() const { return done_; }
  int64_t total() const { return opt_.total; }
  ProgressMode mode() const { return mode_; }
  bool finished() const { return finished_; }

  // Formatting helpers, exposed for tests: "1h02m", "3m05s", "12.3s"; "1.23k/s".
  static std::string format_duration(double seconds);
  static std::string format_rate(double per_second);

 private:
  double elapsed() const;
  double rate() const;      // per second since the first update
  std::string eta() const;  // "?" before any work is done
  void draw_bar(bool final);
  void print_line(bool final);

  ProgressOptions opt_;
  ProgressMode mode_;
  Clock::time_point start_;
  Clock::time_point last_draw_;
  int64_t done_ = 0;
  int64_t base_ = 0;  // the first update's count
  bool started_ = false;
  double last_line_pct_ = 0;
  std::string extra_;
  bool finished_ = false;
  bool drawn_ = false;
};

}  // namespace tp::shell
