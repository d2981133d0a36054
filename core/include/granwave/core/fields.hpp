// Space-time fields in NetCDF-4 (docs/cli.md, "fields.nc"): dimensions (time, z, x), one
// variable per field, each sample the mean over one time window (CF cell_methods
// "time: mean", bounds in time_bnds). Coordinates are in model units: z in L from the driven
// wall's inner envelope, x in L, time in 1/omega_p. Every variable's values are numbers of a
// scale: its `units` is "1" (what UDUNITS, pint and xarray parse as dimensionless) and its
// `granwave_units` names the scale ("m g d"). The DEM and the continuum solver write the same
// layout so that one analysis serves both.
//
// Global attributes every writer sets (the analysis reads them): omega, k, mode,
// windows_per_period, window_length, periods, discard_periods, origin (dem|continuum|...),
// width_d, granwave_version, and `case` (the resolved case file).
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <variant>
#include <vector>

namespace granwave {

using Attribute = std::variant<double, std::int64_t, std::string>;

// A variable's units as every granwave NetCDF file writes them: `units` "1" (a number of a model
// scale: what UDUNITS, pint and xarray parse as dimensionless; "m g d" would read as metre gram
// day) and `granwave_units` the scale. InputError naming the file where netCDF fails.
void put_model_units(int ncid, int var, const std::string& scale, const std::filesystem::path& file);

struct FieldSpec {
  std::string name;       // variable name, e.g. "E"
  std::string long_name;  // CF long_name
  std::string units;      // the scale ("m g d"): written as granwave_units, with units = "1"
};

struct FieldsLayout {
  std::vector<double> x;  // [L], size nx
  std::vector<double> z;  // [L], size nz
  std::vector<FieldSpec> fields;
  std::map<std::string, Attribute> attributes;  // global attributes
  // The time coordinate's offset from the window's centre [1/omega_p]: 0 for a time mean over
  // the window; a mean of samples whose mean time is not the centre gives that time (the DEM's
  // samples, at the ends of steps wS + si, ..., wS + S, lie half an interval si past it), so
  // that the analysis' phase lock e^{-i omega t} sees when the window was sampled.
  double time_offset = 0.0;
};

// Streams frames to DIR/fields.nc through a temporary file; memory stays one frame.
// Without close() (an exception, an interrupted run) the temporary is removed.
class FieldsWriter {
 public:
  FieldsWriter(const std::filesystem::path& file, const FieldsLayout& layout);
  ~FieldsWriter();
  FieldsWriter(const FieldsWriter&) = delete;
  FieldsWriter& operator=(const FieldsWriter&) = delete;

  // One window: its bounds [t0, t1] (its time: the centre plus the layout's time_offset) and,
  // per field in layout order, nz*nx values (z-major).
  void append(double t0, double t1, const std::vector<const double*>& frames);
  // Finishes the file and renames it into place.
  void close();
  [[nodiscard]] std::size_t frames() const { return nt_; }

 private:
  std::filesystem::path target_, tmp_;
  int ncid_ = -1;
  int time_var_ = -1, bnds_var_ = -1;
  std::vector<int> vars_;
  std::size_t nx_, nz_, nt_ = 0;
  double time_offset_ = 0.0;
};

// Read access for the analysis; throws InputError naming the file for anything malformed.
class FieldsReader {
 public:
  explicit FieldsReader(const std::filesystem::path& file);
  ~FieldsReader();
  FieldsReader(const FieldsReader&) = delete;
  FieldsReader& operator=(const FieldsReader&) = delete;

  [[nodiscard]] const std::vector<double>& x() const { return x_; }
  [[nodiscard]] const std::vector<double>& z() const { return z_; }
  [[nodiscard]] const std::vector<double>& time() const { return t_; }  // each window's time (its centre + time_offset)
  [[nodiscard]] const std::vector<FieldSpec>& fields() const { return fields_; }
  [[nodiscard]] bool has_attribute(const std::string& name) const;
  [[nodiscard]] double number(const std::string& name) const;  // a numeric global attribute
  [[nodiscard]] std::string text(const std::string& name) const;
  // Frame `t` of field `name`: nz*nx values, z-major.
  void read_frame(const std::string& name, std::size_t t, std::vector<double>& out) const;
  // Frames [t, t + count) in one read (one HDF5 call instead of `count`).
  void read_frames(const std::string& name, std::size_t t, std::size_t count, std::vector<double>& out) const;
  [[nodiscard]] const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
  int ncid_ = -1;
  std::vector<double> x_, z_, t_;
  std::vector<FieldSpec> fields_;
};

}  // namespace granwave
