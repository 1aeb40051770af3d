// Implementation of the progress bar and of the plain periodic progress lines.
#include "shell/progress.h"

#include <sys/ioctl.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

namespace tp::shell {
namespace {

ProgressMode resolve_mode(ProgressMode m, FILE* stream) {
  if (m != ProgressMode::automatic) return m;
  if (const char* env = std::getenv("TP_PROGRESS")) {
    if (!std::strcmp(env, "bar")) return ProgressMode::bar;
    if (!std::strcmp(env, "lines")) return ProgressMode::lines;
    if (!std::strcmp(env, "off")) return ProgressMode::off;
  }
  return isatty(fileno(stream)) ? ProgressMode::bar : ProgressMode::lines;
}

int terminal_width(FILE* stream) {
  winsize ws{};
  if (ioctl(fileno(stream), TIOCGWINSZ, &ws) == 0 && ws.ws_col > 20) return ws.ws_col;
  return 80;
}

}  // namespace

Progress::Progress(ProgressOptions options)
    : opt_(std::move(options)), mode_(resolve_mode(opt_.mode, opt_.stream)) {
  if (opt_.total <= 0) {
    throw std::invalid_argument("progress total must be a positive count (got " +
                                std::to_string(opt_.total) + ")");
  }
  if (!(opt_.line_every_s > 0) || !(opt_.line_every_pct > 0)) {
    throw std::invalid_argument("progress intervals must be positive");
  }
  start_ = last_draw_ = Clock::now();
}

Progress::~Progress() {
  if (!finished_) finish();
}

double Progress::elapsed() const {
  return std::chrono::duration<double>(Clock::now() - start_).count();
}

std::string Progress::format_duration(double s) {
  char buf[32];
  if (!std::isfinite(s) || s < 0) return "?";
  if (s < 60) {
    std::snprintf(buf, sizeof buf, "%.1fs", s);
  } else if (s < 3600) {
    const int t = static_cast<int>(s + 0.5);
    std::snprintf(buf, sizeof buf, "%dm%02ds", t / 60, t % 60);
  } else {
    const int t = static_cast<int>(s / 60 + 0.5);
    std::snprintf(buf, sizeof buf, "%dh%02dm", t / 60, t % 60);
  }
  return buf;
}

std::string Progress::format_rate(double r) {
  char buf[32];
  if (!std::isfinite(r) || r < 0) return "?/s";
  if (r >= 1e9) {
    std::snprintf(buf, sizeof buf, "%.2fG/s", r / 1e9);
  } else if (r >= 1e6) {
    std::snprintf(buf, sizeof buf, "%.2fM/s", r / 1e6);
  } else if (r >= 1e4) {
    std::snprintf(buf, sizeof buf, "%.1fk/s", r / 1e3);
  } else if (r >= 100) {
    std::snprintf(buf, sizeof buf, "%.0f/s", r);
  } else {
    std::snprintf(buf, sizeof buf, "%.2f/s", r);
  }
  return buf;
}

void Progress::update(int64_t done, const std::string& extra) {
  if (finished_) return;
  done_ = std::clamp<int64_t>(done, 0, opt_.total);
  // The first count is where the job starts (a resumed run starts part-way): the rate and the
  // ETA count the work done from there, not the work done before this process.
  if (!started_) {
    base_ = done_;
    started_ = true;
  }
  extra_ = extra;
  const auto now = Clock::now();
  const double since = std::chrono::duration<double>(now - last_draw_).count();
  switch (mode_) {
    case ProgressMode::off:
      return;
    case ProgressMode::bar:
      // Redraw at most ~10 times a second: a terminal is slow compared with a fast loop.
      if (since >= 0.1 || !drawn_) {
        draw_bar(false);
        last_draw_ = now;
      }
      return;
    case ProgressMode::lines: {
      const double pct = 100.0 * static_cast<double>(done_) / static_cast<double>(opt_.total);
      const double step = opt_.line_every_pct;
      if (done_ < opt_.total && (std::floor(pct / step) > std::floor(last_line_pct_ / step) ||
                                 since >= opt_.line_every_s)) {
        print_line(false);
        last_line_pct_ = pct;
        last_draw_ = now;
      }
      return;
    }
    case ProgressMode::automatic:
      return;
  }
}

void Progress::finish(const std::string& extra) {
  if (finished_) return;
  if (!extra.empty()) extra_ = extra;
  finished_ = true;
  if (mode_ == ProgressMode::bar) draw_bar(true);
  if (mode_ == ProgressMode::lines) print_line(true);
}

double Progress::rate() const {
  const double t = elapsed();
  return t > 0 ? static_cast<double>(done_ - base_) / t : 0;
}

std::string Progress::eta() const {
  const double r = rate();
  return r > 0 ? format_duration(static_cast<double>(opt_.total - done_) / r) : std::string("?");
}

void Progress::draw_bar(bool final) {
  const double t = elapsed();
  const double frac = static_cast<double>(done_) / static_cast<double>(opt_.total);
  const double rate = this->rate();
  // Appended piece by piece: GCC 12 warns falsely (-Wrestrict) on " " + std::string&&.
  std::string right(1, ' ');
  right += std::to_string(done_);
  right += '/';
  right += std::to_string(opt_.total);
  right += ' ';
  right += format_rate(rate);
  right += ' ';
  if (final) {
    right += format_duration(t);
  } else {
    right += "ETA ";
    right += eta();
  }
  if (!extra_.empty()) right += "  " + extra_;
  const int width = terminal_width(opt_.stream);
  const int bar =
      std::max(10, std::min(40, width - static_cast<int>(opt_.label.size() + right.size() + 8)));
  const int filled = static_cast<int>(frac * bar + 1e-9);
  std::string line = "\r" + opt_.label + " [" + std::string(filled, '#') +
                     std::string(bar - filled, '.') + "] " +
                     std::to_string(static_cast<int>(frac * 100)) + "%" + right;
  if (static_cast<int>(line.size()) > width) line.resize(width);
  // \x1b[K clears what a longer previous line left behind.
  std::fprintf(opt_.stream, "%s\x1b[K%s", line.c_str(), final ? "\n" : "");
  std::fflush(opt_.stream);
  drawn_ = true;
}

void Progress::print_line(bool final) {
  const double t = elapsed();
  const double rate = this->rate();
  const int pct = static_cast<int>(100.0 * static_cast<double>(done_) / opt_.total);
  std::string line = opt_.label + ": " + std::to_string(done_) + "/" + std::to_string(opt_.total) +
                     " (" + std::to_string(pct) + "%) " + format_rate(rate);
  if (final) {
    line += " done in " + format_duration(t);
  } else {
    line += " elapsed " + format_duration(t) + " ETA " + eta();
  }
  if (!extra_.empty()) line += "  " + extra_;
  std::fprintf(opt_.stream, "%s\n", line.c_str());
  std::fflush(opt_.stream);
}

}  // namespace tp::shell
