// DIR/granwave.log (apps/run_log.hpp): what a run, a DEM run or a preparation writes beside its
// outputs. Header-only: the subcommands in granwave.cpp and the pipeline share it.
#pragma once

#include <omp.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <ctime>
#include <filesystem>
#include <string>

#include "granwave/core/case.hpp"
#include "granwave/core/version.hpp"
#include "pipeline.hpp"

namespace granwave::app {

// A run's log, DIR/granwave.log, as LAMMPS users find log.lammps: the command line, version,
// case, machine, and every message the run prints, each with its time; the stages' outcomes
// and how the run ended. A study's run started with --jobs has its stderr there already (the
// parent opens it): the log is then stderr itself, not a second copy.
class RunLog {
 public:
  // append: a resumed run's log goes on after the interrupted one's.
  void open(const std::filesystem::path& dir, const Case& c, int threads, bool append = false) {
    close();
    const std::filesystem::path file = dir / "granwave.log";
    struct stat a {}, b {};
    const bool is_stderr = ::fstat(STDERR_FILENO, &a) == 0 && ::stat(file.c_str(), &b) == 0 &&
                           a.st_dev == b.st_dev && a.st_ino == b.st_ino;
    f_ = is_stderr ? stderr : std::fopen(file.c_str(), append ? "a" : "w");
    if (!f_) return;  // a log that cannot be written does not stop the run
    char host[256] = "?";
    ::gethostname(host, sizeof host - 1);
    std::fprintf(f_, "granwave.log: %s\ncommand: %s\ncase: %s (as run: %s)\nmachine: %s, %d CPUs, %d threads\n",
                 version_string().c_str(), g_command_line.c_str(), c.source.c_str(),
                 (dir / "case.resolved.toml").c_str(), host, omp_get_num_procs(), threads);
    line("started");
  }
  void line(const std::string& text) {
    if (!f_) return;
    const std::time_t now = std::time(nullptr);
    char when[32];
    std::strftime(when, sizeof when, "%Y-%m-%d %H:%M:%S", std::localtime(&now));
    std::fprintf(f_, "[%s] %s\n", when, text.c_str());
    std::fflush(f_);
  }
  // A line for the log alone (the terminal already has its own form of it).
  [[nodiscard]] bool mirrors() const { return f_ && f_ != stderr; }
  void close() {
    if (f_ && f_ != stderr) std::fclose(f_);
    f_ = nullptr;
  }
  ~RunLog() { close(); }

 private:
  std::FILE* f_ = nullptr;
};

}  // namespace granwave::app
