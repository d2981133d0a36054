#include "granwave/core/fields.hpp"

#include <dlfcn.h>
#include <link.h>
#include <netcdf.h>

#include <cmath>
#include <cstring>
#include <system_error>

#include "granwave/core/atomic_file.hpp"
#include "granwave/core/errors.hpp"

namespace granwave {

namespace {

// A write that fails (a full disk) can leave a file open inside HDF5 after nc_close has
// failed, and HDF5's exit handler then crashes closing it (H5F__close_cb from
// H5_term_library): the run would end in SIGSEGV instead of its message and exit 1. HDF5's
// exit handler is not installed, in every HDF5 library in the process (netCDF's, and PETSc's
// MPI build), before any HDF5 call: the files granwave finishes it closes itself, and what a
// failed run leaves open is its temporary, which it removes.
int disable_hdf5_atexit(struct dl_phdr_info* info, size_t, void*) {
  const char* name = info->dlpi_name;
  if (name == nullptr || std::strstr(name, "libhdf5") == nullptr || std::strstr(name, "_hl") != nullptr) return 0;
  if (void* lib = ::dlopen(name, RTLD_LAZY | RTLD_NOLOAD)) {
    using Fn = int (*)();
    if (auto fn = reinterpret_cast<Fn>(::dlsym(lib, "H5dont_atexit"))) fn();
    ::dlclose(lib);
  }
  return 0;
}
[[maybe_unused]] const bool kHdf5AtExitDisabled = [] {
  dl_iterate_phdr(disable_hdf5_atexit, nullptr);
  return true;
}();

void check_write(int status, const std::filesystem::path& file, const char* what) {
  if (status != NC_NOERR)
    throw RunError(file.string() + ": NetCDF " + what + ": " + nc_strerror(status) + free_space_note(file));
}
void check_read(int status, const std::filesystem::path& file, const std::string& what) {
  if (status != NC_NOERR)
    throw InputError({{file.string(), what, "", std::string("NetCDF: ") + nc_strerror(status)}});
}

void put_text_att(int ncid, int var, const char* name, const std::string& value,
                  const std::filesystem::path& file) {
  check_write(nc_put_att_text(ncid, var, name, value.size(), value.c_str()), file, name);
}

int def_coord(int ncid, int dim, const char* name, const char* long_name, const char* scale,
              const std::filesystem::path& file) {
  int var = -1;
  check_write(nc_def_var(ncid, name, NC_DOUBLE, 1, &dim, &var), file, name);
  put_text_att(ncid, var, "long_name", long_name, file);
  put_model_units(ncid, var, scale, file);
  return var;
}

std::string read_text_att(int ncid, int var, const char* name) {
  std::size_t len = 0;
  if (nc_inq_attlen(ncid, var, name, &len) != NC_NOERR) return {};
  std::string s(len, '\0');
  if (nc_get_att_text(ncid, var, name, s.data()) != NC_NOERR) return {};
  return s;
}

}  // namespace

void put_model_units(int ncid, int var, const std::string& scale, const std::filesystem::path& file) {
  put_text_att(ncid, var, "units", "1", file);
  put_text_att(ncid, var, "granwave_units", scale, file);
}

FieldsWriter::FieldsWriter(const std::filesystem::path& file, const FieldsLayout& layout)
    : target_(file), tmp_(temporary_path_for(file)), nx_(layout.x.size()), nz_(layout.z.size()),
      time_offset_(layout.time_offset) {
  check_write(nc_create(tmp_.c_str(), NC_NETCDF4 | NC_CLOBBER, &ncid_), tmp_, "create");
  try {
    int dt = -1, dz = -1, dx = -1, db = -1;
    check_write(nc_def_dim(ncid_, "time", NC_UNLIMITED, &dt), tmp_, "def_dim time");
    check_write(nc_def_dim(ncid_, "z", nz_, &dz), tmp_, "def_dim z");
    check_write(nc_def_dim(ncid_, "x", nx_, &dx), tmp_, "def_dim x");
    check_write(nc_def_dim(ncid_, "nv", 2, &db), tmp_, "def_dim nv");
    time_var_ = def_coord(ncid_, dt, "time",
                          time_offset_ == 0.0 ? "time at the window centre, in units of 1/omega_p"
                                              : "mean time of the window's samples (its centre + time_offset), "
                                                "in units of 1/omega_p",
                          "1/omega_p", tmp_);
    if (time_offset_ != 0.0)
      check_write(nc_put_att_double(ncid_, time_var_, "time_offset", NC_DOUBLE, 1, &time_offset_), tmp_,
                  "time_offset");
    // axis = "T" says which coordinate is time to readers that cannot tell it from the units
    // (it is in 1/omega_p): ParaView's CF reader steps through the windows by it.
    put_text_att(ncid_, time_var_, "bounds", "time_bnds", tmp_);
    put_text_att(ncid_, time_var_, "axis", "T", tmp_);
    const int bdims[2] = {dt, db};
    check_write(nc_def_var(ncid_, "time_bnds", NC_DOUBLE, 2, bdims, &bnds_var_), tmp_, "time_bnds");
    const int zv = def_coord(ncid_, dz, "z",
                             "height above the driven wall's inner envelope, in units of L", "L",
                             tmp_);
    put_text_att(ncid_, zv, "axis", "Z", tmp_);
    put_text_att(ncid_, zv, "positive", "up", tmp_);
    const int xv = def_coord(ncid_, dx, "x", "position across the periodic strip, in units of L",
                             "L", tmp_);
    put_text_att(ncid_, xv, "axis", "X", tmp_);
    const int fdims[3] = {dt, dz, dx};
    for (const auto& f : layout.fields) {
      int v = -1;
      check_write(nc_def_var(ncid_, f.name.c_str(), NC_DOUBLE, 3, fdims, &v), tmp_, "def_var");
      const std::size_t chunk[3] = {1, nz_, nx_};
      check_write(nc_def_var_chunking(ncid_, v, NC_CHUNKED, chunk), tmp_, "chunking");
      // Each chunk is one whole frame, written once: HDF5's chunk cache (netCDF's default
      // per variable) would only hold written frames in memory, so the writer's resident
      // size would grow with the run. Room for one chunk.
      check_write(nc_set_var_chunk_cache(ncid_, v, chunk[0] * chunk[1] * chunk[2] * sizeof(double), 1, 1.0f), tmp_,
                  "chunk cache");
      put_text_att(ncid_, v, "long_name", f.long_name, tmp_);
      put_model_units(ncid_, v, f.units, tmp_);
      put_text_att(ncid_, v, "cell_methods", "time: mean", tmp_);
      vars_.push_back(v);
    }
    put_text_att(ncid_, NC_GLOBAL, "Conventions", "CF-1.8", tmp_);
    for (const auto& [name, value] : layout.attributes) {
      if (auto d = std::get_if<double>(&value))
        check_write(nc_put_att_double(ncid_, NC_GLOBAL, name.c_str(), NC_DOUBLE, 1, d), tmp_, "att");
      else if (auto i = std::get_if<std::int64_t>(&value)) {
        const long long ll = *i;
        check_write(nc_put_att_longlong(ncid_, NC_GLOBAL, name.c_str(), NC_INT64, 1, &ll), tmp_, "att");
      } else
        put_text_att(ncid_, NC_GLOBAL, name.c_str(), std::get<std::string>(value), tmp_);
    }
    check_write(nc_enddef(ncid_), tmp_, "enddef");
    check_write(nc_put_var_double(ncid_, zv, layout.z.data()), tmp_, "put z");
    check_write(nc_put_var_double(ncid_, xv, layout.x.data()), tmp_, "put x");
  } catch (...) {
    nc_close(ncid_);
    std::error_code ec;
    std::filesystem::remove(tmp_, ec);
    throw;
  }
}

FieldsWriter::~FieldsWriter() {
  if (ncid_ >= 0) {
    nc_close(ncid_);
    std::error_code ec;
    std::filesystem::remove(tmp_, ec);
  }
}

void FieldsWriter::append(double t0, double t1, const std::vector<const double*>& frames) {
  if (frames.size() != vars_.size()) throw RunError("FieldsWriter: wrong number of fields");
  const double tc = 0.5 * (t0 + t1) + time_offset_;
  const double bnds[2] = {t0, t1};
  const std::size_t start1[1] = {nt_}, count1[1] = {1};
  check_write(nc_put_vara_double(ncid_, time_var_, start1, count1, &tc), tmp_, "put time");
  const std::size_t start2[2] = {nt_, 0}, count2[2] = {1, 2};
  check_write(nc_put_vara_double(ncid_, bnds_var_, start2, count2, bnds), tmp_, "put time_bnds");
  const std::size_t start[3] = {nt_, 0, 0}, count[3] = {1, nz_, nx_};
  for (std::size_t f = 0; f < vars_.size(); ++f)
    check_write(nc_put_vara_double(ncid_, vars_[f], start, count, frames[f]), tmp_, "put field");
  ++nt_;
}

void FieldsWriter::close() {
  check_write(nc_close(ncid_), tmp_, "close");
  ncid_ = -1;
  commit_file(tmp_, target_);
}

FieldsReader::FieldsReader(const std::filesystem::path& file) : path_(file) {
  if (!std::filesystem::exists(file))
    throw InputError({{file.string(), "", "", "no such file"}});
  check_read(nc_open(file.c_str(), NC_NOWRITE, &ncid_), file, "open");
  auto coord = [&](const char* name, std::vector<double>& out) {
    int dim = -1, var = -1;
    std::size_t n = 0;
    check_read(nc_inq_dimid(ncid_, name, &dim), file, std::string("dimension ") + name);
    check_read(nc_inq_dimlen(ncid_, dim, &n), file, name);
    check_read(nc_inq_varid(ncid_, name, &var), file, std::string("variable ") + name);
    out.resize(n);
    if (n) check_read(nc_get_var_double(ncid_, var, out.data()), file, name);
  };
  try {
    coord("time", t_);
    coord("z", z_);
    coord("x", x_);
    int dt = -1, dz = -1, dx = -1, nvars = 0;
    nc_inq_dimid(ncid_, "time", &dt);
    nc_inq_dimid(ncid_, "z", &dz);
    nc_inq_dimid(ncid_, "x", &dx);
    check_read(nc_inq_nvars(ncid_, &nvars), file, "variables");
    for (int v = 0; v < nvars; ++v) {
      int ndims = 0;
      int dims[NC_MAX_VAR_DIMS];
      char name[NC_MAX_NAME + 1];
      nc_inq_var(ncid_, v, name, nullptr, &ndims, dims, nullptr);
      if (ndims == 3 && dims[0] == dt && dims[1] == dz && dims[2] == dx) {
        // The scale: granwave_units where a writer gave it, else units (another program's file).
        std::string scale = read_text_att(ncid_, v, "granwave_units");
        if (scale.empty()) scale = read_text_att(ncid_, v, "units");
        fields_.push_back({name, read_text_att(ncid_, v, "long_name"), scale});
        // Frames are read in order, each chunk once: a cache of one chunk, not netCDF's
        // default 16 MB per variable, which would keep every field's last chunks resident.
        // (Only a saving: a file the call fails on is read as before.)
        int storage = 0;
        std::size_t chunk[3] = {0, 0, 0};
        if (nc_inq_var_chunking(ncid_, v, &storage, chunk) == NC_NOERR && storage == NC_CHUNKED)
          nc_set_var_chunk_cache(ncid_, v, chunk[0] * chunk[1] * chunk[2] * sizeof(double), 1, 1.0f);
      }
    }
    if (fields_.empty())
      throw InputError({{file.string(), "", "", "no variable with dimensions (time, z, x)"}});
    for (std::size_t i = 1; i < t_.size(); ++i)
      if (!(t_[i] > t_[i - 1]))
        throw InputError({{file.string(), "time", "", "must increase"}});
  } catch (...) {
    nc_close(ncid_);
    throw;
  }
}

FieldsReader::~FieldsReader() {
  if (ncid_ >= 0) nc_close(ncid_);
}

bool FieldsReader::has_attribute(const std::string& name) const {
  return nc_inq_att(ncid_, NC_GLOBAL, name.c_str(), nullptr, nullptr) == NC_NOERR;
}

double FieldsReader::number(const std::string& name) const {
  nc_type type{};
  std::size_t len = 0;
  if (nc_inq_att(ncid_, NC_GLOBAL, name.c_str(), &type, &len) != NC_NOERR || len != 1 ||
      type == NC_CHAR || type == NC_STRING)
    throw InputError({{path_.string(), "attribute " + name, "",
                       "the file must carry a numeric global attribute '" + name + "'"}});
  double v = 0.0;
  check_read(nc_get_att_double(ncid_, NC_GLOBAL, name.c_str(), &v), path_, name);
  if (!std::isfinite(v))
    throw InputError({{path_.string(), "attribute " + name, std::to_string(v), "must be finite"}});
  return v;
}

std::string FieldsReader::text(const std::string& name) const {
  return read_text_att(ncid_, NC_GLOBAL, name.c_str());
}

void FieldsReader::read_frame(const std::string& name, std::size_t t, std::vector<double>& out) const {
  read_frames(name, t, 1, out);
}

void FieldsReader::read_frames(const std::string& name, std::size_t t, std::size_t n,
                               std::vector<double>& out) const {
  int var = -1;
  check_read(nc_inq_varid(ncid_, name.c_str(), &var), path_, "variable " + name);
  out.resize(n * z_.size() * x_.size());
  const std::size_t start[3] = {t, 0, 0}, count[3] = {n, z_.size(), x_.size()};
  check_read(nc_get_vara_double(ncid_, var, start, count, out.data()), path_, name);
}

}  // namespace granwave
