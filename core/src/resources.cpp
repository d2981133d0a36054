#include "granwave/core/resources.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include "granwave/core/errors.hpp"

namespace granwave {

namespace {
constexpr double kProgram = 60e6;          // the program, its libraries, one frame's buffers
constexpr double kPerDisk = 2048;          // the engine and the sampler's per-disk arrays
constexpr double kLuPerUnknown = 1536;     // PETSc's LU of the frequency-domain system
constexpr double kTimeDomainPerNode = 400; // the time-domain solver's vectors (ERK stages)

std::string megabytes(double b) {
  char buf[48];
  if (b >= 1e9)
    std::snprintf(buf, sizeof buf, "%.3g GB", b * 1e-9);
  else
    std::snprintf(buf, sizeof buf, "%.3g MB", b * 1e-6);
  return buf;
}
}  // namespace

MemoryNeed memory_need(const Case& c, Stages stages) {
  MemoryNeed need;
  auto consider = [&](double bytes, const char* stage, const char* keys) {
    if (bytes > need.bytes) need = {bytes, stage, keys};
  };
  const double nx = static_cast<double>(c.sampling.nx), nz = static_cast<double>(c.sampling.nz);
  const double W = static_cast<double>(c.sampling.windows_per_period);
  // The sampler's cell sums (a few arrays of nz x nx per field) beside the engine.
  if (stages != Stages::continuum)
    consider(kPerDisk * static_cast<double>(c.system.particles) + 64.0 * nx * nz * 8.0, "the DEM",
             "system.particles");
  if (stages == Stages::all) {
    const double windows = std::max(0.0, static_cast<double>(c.drive.periods - c.drive.discard_periods)) * W;
    consider(16.0 * windows * nz * (std::floor(nx / 2) + 1) + 8.0 * 128 * nz * nx, "the analysis of the DEM's fields",
             "drive.periods, sampling.windows_per_period, sampling.nx, sampling.nz");
  }
  if (stages != Stages::dem) {
    const double nodes = static_cast<double>(c.continuum.nx) * static_cast<double>(c.continuum.nz + 1);
    if (c.continuum.method == ContinuumMethod::frequency)
      consider(kLuPerUnknown * 2.0 * nodes, "the frequency-domain continuum solve (LU)", "continuum.nx, continuum.nz");
    else
      consider(kTimeDomainPerNode * nodes, "the time-domain continuum solve", "continuum.nx, continuum.nz");
  }
  need.bytes += kProgram;
  return need;
}

double memory_limit(const std::string& where) {
  if (const char* e = std::getenv("GRANWAVE_MEMORY_LIMIT"); e != nullptr && *e != '\0') {
    const std::string s = e;
    char* end = nullptr;
    double v = std::strtod(s.c_str(), &end);
    const std::string suffix = end ? std::string(end) : std::string();
    const double scale = suffix.empty() ? 1.0
                         : suffix == "K" || suffix == "k" ? 1e3
                         : suffix == "M" ? 1e6
                         : suffix == "G" ? 1e9
                         : suffix == "T" ? 1e12
                                         : -1.0;
    if (end == s.c_str() || scale < 0 || !(v >= 0) || !std::isfinite(v))
      throw InputError({{where, "GRANWAVE_MEMORY_LIMIT", s, "must be a number of bytes >= 0, with an optional K, M, G or T; 0 for no limit"}});
    v *= scale;
    return v == 0 ? INFINITY : v;
  }
  std::ifstream in("/proc/meminfo");
  std::string key;
  double kb = 0;
  std::string unit;
  while (in >> key >> kb >> unit)
    if (key == "MemAvailable:") return kb * 1024.0;
  return INFINITY;
}

void check_memory(const Case& c, Stages stages, const std::string& where, int copies) {
  const MemoryNeed need = memory_need(c, stages);
  const double limit = memory_limit(where);
  const double bytes = need.bytes * std::max(1, copies);
  if (bytes <= limit) return;
  throw InputError({{where, need.keys, "an estimated " + megabytes(bytes) + " for " + need.stage +
                                           (copies > 1 ? " (" + std::to_string(copies) + " runs at once)" : std::string()),
                     "must fit the memory available, " + megabytes(limit) +
                         " (set GRANWAVE_MEMORY_LIMIT to a larger size, or 0, to run it anyway: "
                         "the estimate is docs/reliability.md's)"}});
}

}  // namespace granwave
