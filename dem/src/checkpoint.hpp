// Checkpoint files of the driven run and of the preparation (internal to dem/).
// checkpoint.bin: "granwave-checkpoint 3\n", then the payload: the case text's length and
// text, step, time, windows, the CRC-32 of frames.bin's first `windows` records, the rebuild
// and contact-event counts, particle count, the ten arrays (doubles, in particle-id order); then the payload's length (uint64)
// and CRC-32 (uint32). A file that does not check out is refused (InputError).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

#include "granwave/dem/engine.hpp"

namespace granwave::dem {

struct Checkpoint {
  std::string case_text;  // the case it was written for (the packing case, for a preparation)
  std::int64_t step = 0;
  double time = 0;
  std::int64_t windows = 0;  // the driven run's window count; 0 for a preparation
  std::uint32_t frames_crc = 0;  // CRC-32 of frames.bin's first `windows` records
  DynamicState st;           // by particle id
};

void write_checkpoint(const std::filesystem::path& file, const Checkpoint& c);  // atomically
Checkpoint read_checkpoint(const std::filesystem::path& file);  // InputError if missing or malformed

// Whether a checkpoint was written for this case text (compared from the first table on: the
// comment lines before it name the file and the revision).
bool same_case(const std::string& a, const std::string& b);

}  // namespace granwave::dem
