// Progress on stderr for long work: a bar with rate and ETA on a terminal, a plain line every
// ~10 s (and at the end) otherwise. SIGINT/SIGTERM ask the running stage to stop.
#pragma once

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <string>

namespace granwave::app {

inline std::atomic<bool> g_stop_requested{false};

inline void install_stop_handlers() {
  std::signal(SIGINT, [](int) { g_stop_requested = true; });
  std::signal(SIGTERM, [](int) { g_stop_requested = true; });
}

class ProgressLine {
 public:
  ProgressLine(std::string label, std::string unit, double total_units, bool enabled = true)
      : label_(std::move(label)), unit_(std::move(unit)), total_(total_units),
        tty_(::isatty(STDERR_FILENO) != 0), enabled_(enabled), start_(clock::now()), last_(start_) {}

  // fraction in [0, 1]; returns false when a stop was requested.
  bool operator()(double fraction) {
    if (!enabled_) return !g_stop_requested;
    const auto now = clock::now();
    const double elapsed = std::chrono::duration<double>(now - start_).count();
    const bool done = fraction >= 1.0;
    const double since = std::chrono::duration<double>(now - last_).count();
    if ((tty_ && since > 0.2) || (!tty_ && since > 10.0) || done) {
      last_ = now;
      const double rate = elapsed > 0 ? fraction * total_ / elapsed : 0.0;
      const double eta = fraction > 0 ? elapsed * (1.0 - fraction) / fraction : 0.0;
      if (tty_) {
        const int width = 30, filled = static_cast<int>(fraction * width);
        std::fprintf(stderr, "\r%s [%.*s%*s] %5.1f%%  %.3g %s/s  ETA %.0f s ", label_.c_str(),
                     filled, "##############################", width - filled, "",
                     100.0 * fraction, rate, unit_.c_str(), eta);
        if (done) std::fprintf(stderr, "\n");
      } else {
        std::fprintf(stderr, "%s: %.1f%% done, %.3g %s/s, elapsed %.0f s, ETA %.0f s\n",
                     label_.c_str(), 100.0 * fraction, rate, unit_.c_str(), elapsed, eta);
      }
      std::fflush(stderr);
    }
    return !g_stop_requested;
  }

 private:
  using clock = std::chrono::steady_clock;
  std::string label_, unit_;
  double total_;
  bool tty_, enabled_;
  clock::time_point start_, last_;
};

}  // namespace granwave::app
