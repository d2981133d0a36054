// Another code's particles into granwave's fields: LAMMPS (and LIGGGHTS) text dumps of a 2D
// strip, coarse-grained by the engines' own FieldSampler (docs/fit.md, "Fields from other
// codes").
//
// A dump is read frame by frame (plain or gzip, by content), each frame's rows ordered by `id`
// where it has one. Per frame the contacts come from the positions and radii (the vertical is
// the dump's y): per disk its elastic energy, sum_j (1/2)(1/2) kn delta_ij^2, and the spring
// part kn delta of its normal contact forces for F and the stress moment; a positions dump has
// no tangential or damping forces, so F and the stress are the springs' (the engines' include
// both). K, m v^2 / 2 + I w^2 / 2 with a disk's I = m R^2 / 2, where the dump has vx, vy and a
// mass (its `mass` column or a given area density); omegaz where it has it.
//
// Time: the drive's phase zero is the start step (default: the first frame's); a step s is
// t = 2 pi (s - start) / (omega P) in 1/omega_p for a period of P steps (need not be whole).
// Each frame stands for the dump interval I before it, (s - I, s], as the engine's sample after
// step s does; a window of P / W steps is the mean of its frames weighted by how much of that
// interval lies in it, and its time coordinate is its centre plus I / 2 (the frames' mean time).
// Only whole windows are written.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace granwave::dem {

struct DumpFrame {
  std::int64_t step = 0;
  double box[3][2] = {};           // lo, hi per axis
  std::vector<std::string> names;  // the ATOMS columns
  std::vector<double> values;      // rows x columns, rows by id where the dump has one
  std::size_t rows = 0;
  [[nodiscard]] int column(const std::string& name) const;  // -1 if absent
  [[nodiscard]] double at(std::size_t row, int col) const { return values[row * names.size() + static_cast<std::size_t>(col)]; }
};

// Frames of one dump file in order; InputError naming the file and line for anything that is
// not a text dump.
class DumpReader {
 public:
  explicit DumpReader(const std::filesystem::path& file);
  ~DumpReader();
  DumpReader(const DumpReader&) = delete;
  DumpReader& operator=(const DumpReader&) = delete;
  // The next frame into f; false at the end of the file.
  bool next(DumpFrame& f);
  [[nodiscard]] std::string where() const;  // FILE:LINE of the last line read
  [[nodiscard]] std::uintmax_t offset() const;  // bytes of the file read so far

 private:
  bool line(std::string& out);  // false at the end of the file
  std::filesystem::path file_;
  void* gz_ = nullptr;  // gzFile
  std::int64_t lineno_ = 0;
  std::vector<char> buf_;
};

class Engine;

// The engine's particles as a LAMMPS text dump (OVITO, LAMMPS' read_dump, coarse_grain_dumps):
// `id type radius x y vx vy omegaz mass`, types 1 disks, 2 the bottom wall row, 3 the top one
// (as granwave's LAMMPS data files), the model's units (lengths in d, time in tau, masses
// d^2), every value to 17 digits so that a coarse-graining of it gives the run's own E, T and
// K to round-off. The velocities are the full-step ones: write after a step that made them.
// One gzip file per segment of a run, OUT/dump_<first step, 12 digits>.lammpstrj.gz, written
// under a .part name until closed, so that a run resumed from a checkpoint can remove the
// segments after it (remove_dumps_after) and write them again.
class DumpWriter {
 public:
  DumpWriter(const std::filesystem::path& dir, std::int64_t first_step);
  ~DumpWriter();  // (a writer not closed leaves its .part, which a resume removes)
  DumpWriter(const DumpWriter&) = delete;
  DumpWriter& operator=(const DumpWriter&) = delete;
  void write(const Engine& e, std::int64_t step);
  void close();

 private:
  std::filesystem::path part_, file_;
  void* gz_ = nullptr;
  std::string buf_;
};

// Removes dir's dump segments that start at or after `step`, and any unfinished one.
void remove_dumps_after(const std::filesystem::path& dir, std::int64_t step);
// Cuts a plain-text dump before its first frame at or after `step` (LAMMPS' own dump of a run
// resumed from that step, which writes that frame again).
void truncate_dump_at(const std::filesystem::path& file, std::int64_t step);

struct CoarseGrainOptions {
  std::vector<std::filesystem::path> dumps;  // frames in time order, across the files
  double period_steps = 0;                   // the drive's period in time steps
  double omega = 1;                          // its angular frequency [omega_p]
  std::int64_t mode = 1;                     // its x mode: sin(2 pi mode x / L); 0: a flat piston
  std::int64_t windows_per_period = 16, discard_periods = 10, blocks = 8;
  std::int64_t nx = 64, nz = 64;
  double kn = 4000;                          // normal stiffness, the dump's force per length
  double density = 0;                        // density for masses m = rho pi R^2, a slab's rho 4/3 pi R^3 (0: none)
  std::int64_t start_step = -1;              // the drive's phase zero (-1: the first frame's step)
  int bottom_type = 2, top_type = 3;         // the wall rows' atom types; every other type is a disk
};

struct CoarseGrainResult {
  std::filesystem::path fields_file;
  std::int64_t frames = 0, windows = 0, interval = 0, first_window = 0;
  std::size_t particles = 0;
  double width = 0, z_lo = 0, z_hi = 0, diameter = 0;
  double depth = 0;  // a slab's (3D dump: x, y periodic, z wall-normal); 0 for a strip
  std::vector<std::string> fields;
  std::string kinetic_note;  // how K was made, or why it was left out
};

// Checks the options (InputError naming the option and the rule), coarse-grains the dumps into
// out/fields.nc (written whole or not at all); keep_going is asked once per frame.
CoarseGrainResult coarse_grain_dumps(const CoarseGrainOptions& o, const std::filesystem::path& out,
                                     const std::function<bool(double)>& progress = {});

}  // namespace granwave::dem
