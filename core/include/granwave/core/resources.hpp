// What a run will need of the machine's memory, estimated from its case before anything is
// written, so that a case too large for the machine is refused as bad input (exit 2, naming
// the stage and the keys behind it) instead of running until the kernel kills it.
//
// The stages run one after another, each freeing its memory before the next, so the need is
// the largest stage's: the DEM (preparation and driven run: ~2 KB a disk, as measured at
// 40,000 disks), the analysis (the whole space-time series of one field: analysed windows x nz
// x (nx/2 + 1) complex values), the continuum (frequency domain: PETSc's LU, ~1.5 KB per
// unknown as measured on 64-256 x 960 grids; time domain: a few vectors), plus ~60 MB of
// program and libraries.
#pragma once

#include <cstdint>
#include <string>

#include "granwave/core/case.hpp"

namespace granwave {

struct MemoryNeed {
  double bytes = 0;     // the largest stage's estimate
  std::string stage;    // which stage, in words
  std::string keys;     // the case keys that set its size
};

// Which stages a command runs: the DEM alone (prepare, dem), the continuum alone (continuum),
// or all of them with the analysis (run).
enum class Stages { dem, continuum, all };
MemoryNeed memory_need(const Case& c, Stages stages);

// The limit the need is held to: GRANWAVE_MEMORY_LIMIT (bytes, with an optional K, M, G or T
// suffix; 0 for no limit) where set, else the memory available now (/proc/meminfo's
// MemAvailable; no limit where unreadable). InputError naming `where` for a malformed value.
double memory_limit(const std::string& where = "GRANWAVE_MEMORY_LIMIT");

// InputError naming the case file `where`, the stage, its keys, the estimate and the limit,
// and how to go past it on purpose, when `copies` runs of it at once (a study's --jobs) need
// more than memory_limit.
void check_memory(const Case& c, Stages stages, const std::string& where, int copies = 1);

}  // namespace granwave
