// fields.nc -> dominant-mode profiles and the space-time power spectrum (docs/physics.md §6).
//
// For every field (time, z, x) in the file: drop the transient periods, x-transform each row
// (FFTW), phase-lock the drive mode at omega over the remaining whole periods (core's
// PhaseLock, with the window-mean correction), split the periods into blocks for standard
// errors, and write profile_<field>.csv. The (k_m, omega_n) power per z-row goes to
// spectrum.nc, and analysis.json gives, per field, the fraction of the fluctuation power (all
// bins but the space-time mean) held by the imposed (k, omega) and by its 2k and 2 omega
// harmonics, and the drive mode's response spectrum (ResponseSpectrum). omega, k, windows and
// periods come from the file's own attributes.
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "granwave/core/profile.hpp"

namespace granwave::fit {

// Where the drive mode's power lies in frequency: the damped-wave fit reads the response at
// omega only, so it describes the signal where that is most of it. Over the rows of the middle
// half of the strip (away from the walls' own layers), the power of x mode k at each frequency
// bin n omega / M of the M analysed periods, as fractions of all of it but the time mean (bin
// 0): at omega, at the harmonics h omega (h = 2..4), and at every fractional frequency a/b omega
// (b = 2..8, a/b < 4 and not whole) at the bin nearest it (`on_bin` false where b does not
// divide M: the bin then holds only part of a line there).
struct ResponseLine {
  int a = 0, b = 1;          // frequency a/b omega
  double frequency = 0;      // a / b, in units of omega
  double bin_frequency = 0;  // the bin's, in units of omega
  bool on_bin = true;
  double fraction = 0;
};
struct ResponseSpectrum {
  std::size_t first_row = 0, rows = 0;  // the z rows summed
  double resolution = 0;                // bin width, in units of omega: 1 / M
  double drive = 0;                     // fraction at omega
  std::vector<ResponseLine> harmonics, subharmonics;
  ResponseLine largest_subharmonic;     // fraction 0 where none is resolved
  // Fewer than half the power at omega, or more than a quarter at one subharmonic bin.
  static constexpr double kDriveMin = 0.5, kSubharmonicMax = 0.25;
  std::string warning;                  // empty when neither
};
// The fractions from the drive mode's power per bin |n| (index 0 the time mean, excluded) of
// M periods: analyse_fields' computation, public for tests and for other spectra.
ResponseSpectrum response_spectrum(const std::vector<double>& power_by_bin, std::size_t periods);

struct FieldAnalysis {
  std::string field;
  Profile profile;
  double mode_power_fraction = 0;   // imposed (k, omega)
  double k2_power_fraction = 0;     // (2k, omega); 0 if 2k is beyond the grid
  double omega2_power_fraction = 0; // (k, 2 omega)
  ResponseSpectrum response;
  std::filesystem::path profile_file;
  std::filesystem::path blocks_file;  // profile_<field>_blocks.csv; empty for noise-free sources
};

struct Analysis {
  std::vector<FieldAnalysis> fields;
  std::int64_t periods = 0, discard_periods = 0, blocks = 0, windows_per_period = 0;
  double omega = 0, k = 0;
  std::filesystem::path spectrum_file, summary_file;
};

// Reads `fields_nc`, writes profiles, spectrum.nc and analysis.json into out_dir, all after
// every field is analysed (analysis.json last), so a failed or stopped analysis leaves none of
// them new. blocks_override > 0 and discard_override >= 0 replace the file's blocks and
// discard_periods; `keep_going`, asked between chunks of frames, false stops it (RunError).
// InputError for a file that lacks the metadata or whole periods; RunError for I/O failure.
Analysis analyse_fields(const std::filesystem::path& fields_nc, const std::filesystem::path& out_dir,
                        std::int64_t blocks_override = 0, std::int64_t discard_override = -1,
                        const std::function<bool()>& keep_going = {});

}  // namespace granwave::fit
