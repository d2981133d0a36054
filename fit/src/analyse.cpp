// fields.nc -> profiles, spectrum and power fractions (see analyse.hpp).
#include "granwave/fit/analyse.hpp"

#include <fftw3.h>
#include <netcdf.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <memory>
#include <numeric>
#include <optional>
#include <nlohmann/json.hpp>

#include "granwave/core/atomic_file.hpp"
#include "granwave/core/errors.hpp"
#include "granwave/core/fields.hpp"
#include "granwave/core/mode_projection.hpp"
#include "granwave/core/version.hpp"

namespace granwave::fit {

namespace {

using cplx = std::complex<double>;

struct FftwFree {
  void operator()(void* p) const { fftw_free(p); }
};
struct PlanDestroy {
  void operator()(fftw_plan_s* p) const { fftw_destroy_plan(p); }
};
using Plan = std::unique_ptr<fftw_plan_s, PlanDestroy>;

void nc(int status, const std::filesystem::path& f, const char* what) {
  if (status != NC_NOERR) throw RunError(f.string() + ": NetCDF " + what + ": " + nc_strerror(status));
}

// A count attribute: a whole number from 0 to 1e9 (a file's windows and periods are far
// fewer; the bound keeps the conversion to an integer defined).
std::int64_t whole(const FieldsReader& r, const std::string& name) {
  const double v = r.number(name);
  if (v != std::floor(v) || v < 0 || v > 1e9)
    throw InputError({{r.path().string(), "attribute " + name, format_number(v), "must be a whole number from 0 to 1e9"}});
  return static_cast<std::int64_t>(v);
}

std::string percent(double f) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.0f %%", 100.0 * f);
  return buf;
}

std::string ratio(const ResponseLine& l) {
  return l.b == 1 ? std::to_string(l.a) : std::to_string(l.a) + "/" + std::to_string(l.b);
}

nlohmann::json line_json(const ResponseLine& l) {
  return {{"frequency", l.frequency}, {"ratio", ratio(l)}, {"bin_frequency", l.bin_frequency},
          {"on_bin", l.on_bin}, {"fraction", l.fraction}};
}

nlohmann::json response_json(const ResponseSpectrum& r, const std::vector<double>& z) {
  nlohmann::json h = nlohmann::json::array(), s = nlohmann::json::array();
  for (const auto& l : r.harmonics) h.push_back(line_json(l));
  for (const auto& l : r.subharmonics) s.push_back(line_json(l));
  nlohmann::json j{{"rows", {{"first", r.first_row}, {"count", r.rows}}},
                   {"frequency_unit", "omega"},
                   {"resolution", r.resolution},
                   {"drive", r.drive},
                   {"harmonics", h},
                   {"subharmonics", s},
                   {"largest_subharmonic", line_json(r.largest_subharmonic)},
                   {"warning", r.warning}};
  if (r.rows > 0) j["rows"]["z"] = {z[r.first_row], z[r.first_row + r.rows - 1]};
  return j;
}

}  // namespace

ResponseSpectrum response_spectrum(const std::vector<double>& by_bin, std::size_t M) {
  ResponseSpectrum r;
  if (M == 0 || by_bin.size() < 2) return r;
  r.resolution = 1.0 / static_cast<double>(M);
  double total = 0;
  for (std::size_t n = 1; n < by_bin.size(); ++n) total += by_bin[n];
  auto frac = [&](std::size_t n) { return total > 0 && n < by_bin.size() ? by_bin[n] / total : 0.0; };
  r.drive = frac(M);
  for (int h = 2; h <= 4 && static_cast<std::size_t>(h) * M < by_bin.size(); ++h)
    r.harmonics.push_back({h, 1, double(h), double(h), true, frac(static_cast<std::size_t>(h) * M)});
  for (int b = 2; b <= 8; ++b)
    for (int a = 1; a < 4 * b; ++a) {
      if (std::gcd(a, b) != 1) continue;
      const auto num = static_cast<std::size_t>(a) * M;
      const std::size_t bin = (2 * num + static_cast<std::size_t>(b)) / (2 * static_cast<std::size_t>(b));  // nearest
      // A bin of the time mean or of a whole multiple of omega is not a subharmonic's.
      if (bin == 0 || bin % M == 0 || bin >= by_bin.size()) continue;
      ResponseLine l{a, b, double(a) / b, static_cast<double>(bin) / static_cast<double>(M), num % b == 0, frac(bin)};
      if (l.fraction > r.largest_subharmonic.fraction) r.largest_subharmonic = l;
      r.subharmonics.push_back(l);
    }
  std::string w;
  if (r.drive < ResponseSpectrum::kDriveMin) w = "holds only " + percent(r.drive) + " of its power at the drive frequency";
  if (r.largest_subharmonic.fraction > ResponseSpectrum::kSubharmonicMax ||
      (!w.empty() && r.largest_subharmonic.fraction > 0.05))
    w += std::string(w.empty() ? "holds " : ", and ") + percent(r.largest_subharmonic.fraction) + " at " +
         ratio(r.largest_subharmonic) + " omega";
  if (!w.empty())
    r.warning = "the drive mode " + w + " (middle half of the strip): the damped-wave fit, which reads the response "
                "at omega, describes only part of the signal";
  return r;
}

Analysis analyse_fields(const std::filesystem::path& file, const std::filesystem::path& out,
                        std::int64_t blocks_override, std::int64_t discard_override,
                        const std::function<bool()>& keep_going) {
  FieldsReader in(file);
  Analysis a;
  a.omega = in.number("omega");
  a.k = in.number("k");
  a.windows_per_period = whole(in, "windows_per_period");
  a.discard_periods = discard_override >= 0 ? discard_override : whole(in, "discard_periods");
  const double window = in.number("window_length");
  const std::int64_t mode = whole(in, "mode");
  a.blocks = blocks_override > 0 ? blocks_override : (in.has_attribute("blocks") ? whole(in, "blocks") : 8);
  const std::string where = file.string();
  if (!(a.omega > 0)) throw InputError({{where, "attribute omega", format_number(a.omega), "must be > 0"}});
  if (a.windows_per_period < 3)
    throw InputError({{where, "attribute windows_per_period", std::to_string(a.windows_per_period), "must be >= 3"}});
  const auto& x = in.x();
  const auto& z = in.z();
  const std::size_t nx = x.size(), nz = z.size(), W = static_cast<std::size_t>(a.windows_per_period);
  if (2 * static_cast<std::size_t>(mode) >= nx)
    throw InputError({{where, "attribute mode", std::to_string(mode), "the x grid of " + std::to_string(nx) + " points cannot resolve it"}});
  for (std::size_t i = 1; i < nx; ++i)
    if (std::abs((x[i] - x[i - 1]) - 1.0 / static_cast<double>(nx)) > 1e-9)
      throw InputError({{where, "x", "", "must be a uniform grid over the periodic width [0, 1)"}});
  const std::size_t first = static_cast<std::size_t>(a.discard_periods) * W;
  const std::size_t nt_all = in.time().size();
  if (nt_all < first + W)
    throw InputError({{where, "time", std::to_string(nt_all) + " windows",
                       "fewer than discard_periods + 1 whole periods (" + std::to_string(first + W) + " windows, with " +
                           std::to_string(a.discard_periods) + " discarded" +
                           (discard_override >= 0 ? " by --discard-periods" : "") + ")"}});
  // The projection sums e^{-i omega t} over whole periods of evenly spaced windows, and the x
  // transform reads the drive mode at index `mode`: a file whose attributes disagree with its
  // time axis or with each other would give a wrong profile silently (a file written by
  // another program than granwave, docs/fit.md "Fields from your own simulation").
  {
    std::vector<Problem> bad;
    const double two_pi = 2.0 * M_PI;
    if (std::abs(a.k - two_pi * static_cast<double>(mode)) > 1e-9 * std::max(1.0, std::abs(a.k)))
      bad.push_back({where, "attribute k", format_number(a.k),
                     "must be 2 pi mode in units of 1/L (attribute mode = " + std::to_string(mode) + ": k = " +
                         format_number(two_pi * static_cast<double>(mode)) + ")"});
    const double period = two_pi / a.omega;
    if (!(window > 0) || std::abs(window * static_cast<double>(W) - period) > 1e-6 * period)
      bad.push_back({where, "attribute window_length", format_number(window),
                     "must be one period 2 pi / omega = " + format_number(period) + " over windows_per_period = " +
                         std::to_string(W) + " windows: " + format_number(period / static_cast<double>(W))});
    else {
      const auto& t = in.time();
      for (std::size_t i = 1; i < nt_all; ++i)
        if (std::abs((t[i] - t[i - 1]) - window) > 1e-6 * window) {
          bad.push_back({where, "time", "windows " + std::to_string(i - 1) + " and " + std::to_string(i) + " at " +
                                            format_number(t[i - 1]) + " and " + format_number(t[i]),
                         "must be evenly spaced by window_length = " + format_number(window) + " (no gaps)"});
          break;
        }
    }
    if (!bad.empty()) throw InputError(bad);
  }
  a.periods = static_cast<std::int64_t>((nt_all - first) / W);
  const std::size_t M = static_cast<std::size_t>(a.periods), nt = M * W;
  if (a.blocks < 2 || static_cast<std::size_t>(a.blocks) > M) a.blocks = static_cast<std::int64_t>(std::min<std::size_t>(M, 8));
  const std::size_t nm = nx / 2 + 1;
  // Spectrum window: omega_n = n omega / M for |n| <= 4 M (up to the fourth harmonic).
  const std::size_t nmax = std::min(4 * M, nt / 2);
  const std::size_t nw = 2 * nmax + 1;

  std::filesystem::create_directories(out);
  a.spectrum_file = out / "spectrum.nc";
  const auto tmp_spec = temporary_path_for(a.spectrum_file);
  int ncid = -1;
  nc(nc_create(tmp_spec.c_str(), NC_NETCDF4 | NC_CLOBBER, &ncid), tmp_spec, "create");
  struct NcGuard {
    int& id;
    std::filesystem::path p;
    ~NcGuard() {
      if (id >= 0) {
        nc_close(id);
        std::error_code ec;
        std::filesystem::remove(p, ec);
      }
    }
  } guard{ncid, tmp_spec};
  int dz = -1, dk = -1, dw = -1, vz = -1, vk = -1, vw = -1;
  nc(nc_def_dim(ncid, "z", nz, &dz), tmp_spec, "dim");
  nc(nc_def_dim(ncid, "kx", nm, &dk), tmp_spec, "dim");
  nc(nc_def_dim(ncid, "omega", nw, &dw), tmp_spec, "dim");
  nc(nc_def_var(ncid, "z", NC_DOUBLE, 1, &dz, &vz), tmp_spec, "var");
  nc(nc_def_var(ncid, "kx", NC_DOUBLE, 1, &dk, &vk), tmp_spec, "var");
  nc(nc_def_var(ncid, "omega", NC_DOUBLE, 1, &dw, &vw), tmp_spec, "var");
  auto text = [&](int var, const char* name, const std::string& v) {
    nc(nc_put_att_text(ncid, var, name, v.size(), v.c_str()), tmp_spec, "att");
  };
  // Dimensionless numbers of their scale, named in granwave_units (as in fields.nc).
  auto units = [&](int var, const std::string& scale) { put_model_units(ncid, var, scale, tmp_spec); };
  units(vz, "L");
  text(vz, "long_name", "height above the driven wall, in units of L");
  units(vk, "1/L");
  text(vk, "long_name", "x wavenumber 2 pi m, in units of 1/L (m >= 0; -m is the conjugate)");
  units(vw, "omega_p");
  text(vw, "long_name", "angular frequency, in units of omega_p");
  text(NC_GLOBAL, "Conventions", "CF-1.8");
  text(NC_GLOBAL, "source_file", file.string());
  text(NC_GLOBAL, "granwave_version", version_string());
  std::vector<int> spec_vars;
  const int sdims[3] = {dz, dk, dw};
  for (const auto& f : in.fields()) {
    int v = -1;
    const std::string name = "power_" + f.name;
    nc(nc_def_var(ncid, name.c_str(), NC_FLOAT, 3, sdims, &v), tmp_spec, "var");
    text(v, "long_name", "space-time power |F(k_m, omega_n)|^2 / (nx nt)^2 of " + f.name);
    units(v, f.units.empty() ? "1" : "(" + f.units + ")^2");  // the square of the field's scale
    spec_vars.push_back(v);
  }
  nc(nc_enddef(ncid), tmp_spec, "enddef");
  std::vector<double> kx(nm), om(nw);
  for (std::size_t m = 0; m < nm; ++m) kx[m] = 2.0 * M_PI * static_cast<double>(m);
  for (std::size_t n = 0; n < nw; ++n)
    om[n] = (static_cast<double>(n) - static_cast<double>(nmax)) * a.omega / static_cast<double>(M);
  nc(nc_put_var_double(ncid, vz, z.data()), tmp_spec, "put");
  nc(nc_put_var_double(ncid, vk, kx.data()), tmp_spec, "put");
  nc(nc_put_var_double(ncid, vw, om.data()), tmp_spec, "put");

  // Plans: r2c over x for all rows of a frame; c2c over time for all (z, m) series.
  std::unique_ptr<double, FftwFree> frame(static_cast<double*>(fftw_malloc(sizeof(double) * nz * nx)));
  std::unique_ptr<fftw_complex, FftwFree> rows(static_cast<fftw_complex*>(fftw_malloc(sizeof(fftw_complex) * nz * nm)));
  std::unique_ptr<fftw_complex, FftwFree> series(static_cast<fftw_complex*>(fftw_malloc(sizeof(fftw_complex) * nt * nz * nm)));
  const int n_x = static_cast<int>(nx), n_t = static_cast<int>(nt), howmany_t = static_cast<int>(nz * nm);
  Plan xplan(fftw_plan_many_dft_r2c(1, &n_x, static_cast<int>(nz), frame.get(), nullptr, 1, n_x,
                                    rows.get(), nullptr, 1, static_cast<int>(nm), FFTW_ESTIMATE));
  // series layout [t][z*nm + m]: the time transform runs along stride nz*nm, in place.
  Plan tplan(fftw_plan_many_dft(1, &n_t, howmany_t, series.get(), nullptr, howmany_t, 1,
                                series.get(), nullptr, howmany_t, 1, FFTW_FORWARD, FFTW_ESTIMATE));
  if (!xplan || !tplan) throw RunError("FFTW could not plan the transforms");

  const cplx shift = std::polar(1.0, -a.k * x[0]);  // grid offset (cell centres)
  const double inv_n = 1.0 / static_cast<double>(nx);
  nlohmann::json summary;
  summary["source"] = file.string();
  summary["omega"] = a.omega;
  summary["k"] = a.k;
  summary["mode"] = mode;
  summary["periods_analysed"] = a.periods;
  summary["discard_periods"] = a.discard_periods;
  summary["blocks"] = a.blocks;
  summary["windows_per_period"] = a.windows_per_period;
  const std::string origin = in.text("origin");
  std::vector<float> power(nz * nm * nw);
  std::vector<std::optional<ProfileBlocks>> pending_blocks;  // per field, written after the last
  std::vector<double> amps(nz), raw;
  for (std::size_t fi = 0; fi < in.fields().size(); ++fi) {
    const auto& field = in.fields()[fi];
    PhaseLock lock(nz, a.omega, window, W, M, static_cast<std::size_t>(a.blocks));
    constexpr std::size_t kChunk = 128;  // frames per read: few HDF5 calls, bounded memory
    for (std::size_t t = 0; t < nt; ++t) {
      if (t % kChunk == 0) {
        if (keep_going && !keep_going())
          throw RunError("interrupted: the analysis of " + where + " stopped; " + out.string() + " holds none of its results");
        in.read_frames(field.name, first + t, std::min(kChunk, nt - t), raw);
        // A NaN (a cell no particle visited in a window, in a file from another program) would
        // turn the whole profile and spectrum into NaN without a word.
        for (std::size_t v = 0; v < raw.size(); ++v)
          if (!std::isfinite(raw[v])) {
            const std::size_t w = first + t + v / (nz * nx), j = (v / nx) % nz, i = v % nx;
            throw InputError({{where, "variable " + field.name,
                               format_number(raw[v]) + " in window " + std::to_string(w) + ", cell (z " +
                                   std::to_string(j) + ", x " + std::to_string(i) + ")",
                               "must be finite (a cell that held no particle in a window: write 0 there, as "
                               "granwave's DEM does)"}});
          }
      }
      const auto* src = raw.data() + (t % kChunk) * nz * nx;
      std::copy(src, src + nz * nx, frame.get());
      fftw_execute(xplan.get());
      auto* dst = series.get() + t * nz * nm;
      for (std::size_t j = 0; j < nz; ++j) {
        const auto* c = rows.get() + j * nm;
        for (std::size_t m = 0; m < nm; ++m) {
          dst[j * nm + m][0] = c[m][0];
          dst[j * nm + m][1] = c[m][1];
        }
        const cplx Fm(c[mode][0], c[mode][1]);
        amps[j] = mode == 0 ? Fm.real() * inv_n : -2.0 * inv_n * (Fm * shift).imag();
      }
      lock.add(t, in.time()[first + t], amps.data());
    }
    fftw_execute(tplan.get());
    // Power with the weights of the half-plane m >= 0 (m and -m both counted for 0 < m < nx/2).
    const double norm = 1.0 / (static_cast<double>(nx) * static_cast<double>(nt));
    double total = 0, at_mode = 0, at_2k = 0, at_2w = 0;
    // The drive mode's power per |n| over the middle half of the rows (all of them below 4).
    const std::size_t row0 = nz >= 4 ? nz / 4 : 0, row1 = nz >= 4 ? 3 * nz / 4 : nz;
    std::vector<double> by_bin(nt / 2 + 1, 0.0);
    for (std::size_t t = 0; t < nt; ++t) {
      const long n = t <= nt / 2 ? static_cast<long>(t) : static_cast<long>(t) - static_cast<long>(nt);
      for (std::size_t j = 0; j < nz; ++j)
        for (std::size_t m = 0; m < nm; ++m) {
          const auto* s = series.get()[t * nz * nm + j * nm + m];
          const double pw = (s[0] * s[0] + s[1] * s[1]) * norm * norm;
          const double wgt = (m == 0 || (nx % 2 == 0 && m == nx / 2)) ? 1.0 : 2.0;
          if (!(m == 0 && n == 0)) total += wgt * pw;
          const long an = std::labs(n);
          if (m == static_cast<std::size_t>(mode) && an == static_cast<long>(M)) at_mode += wgt * pw;
          if (m == 2 * static_cast<std::size_t>(mode) && an == static_cast<long>(M) && mode > 0) at_2k += wgt * pw;
          if (m == static_cast<std::size_t>(mode) && an == 2 * static_cast<long>(M)) at_2w += wgt * pw;
          if (m == static_cast<std::size_t>(mode) && j >= row0 && j < row1) by_bin[static_cast<std::size_t>(an)] += pw;
          if (std::labs(n) <= static_cast<long>(nmax))
            power[(j * nm + m) * nw + static_cast<std::size_t>(n + static_cast<long>(nmax))] = static_cast<float>(pw);
        }
    }
    nc(nc_put_var_float(ncid, spec_vars[fi], power.data()), tmp_spec, "put power");

    FieldAnalysis fa;
    fa.field = field.name;
    fa.mode_power_fraction = total > 0 ? at_mode / total : 0;
    fa.k2_power_fraction = total > 0 ? at_2k / total : 0;
    fa.omega2_power_fraction = total > 0 ? at_2w / total : 0;
    fa.response = response_spectrum(by_bin, M);
    fa.response.first_row = row0;
    fa.response.rows = row1 - row0;
    auto& prof = fa.profile;
    prof.set("field", field.name);
    prof.set("source", origin.empty() ? "unknown" : origin);
    prof.set("omega", a.omega);
    prof.set("k", a.k);
    for (const char* key : {"c", "D", "height", "width_d", "diameter_mm", "reference_frequency_hz", "kn", "dimension"})
      if (in.has_attribute(key)) prof.set(key, in.number(key));
    if (in.has_attribute("top_boundary")) prof.set("top_boundary", in.text("top_boundary"));
    prof.set("periods", static_cast<double>(M));
    prof.set("discard_periods", static_cast<double>(a.discard_periods));
    prof.set("blocks", static_cast<double>(a.blocks));
    prof.set("mode_power_fraction", fa.mode_power_fraction);
    prof.set("analysed_from", file.string());
    prof.set("normalisation", "field = sin(kx) Re[P(z) exp(i omega t)]");
    prof.set("version", version_string());
    prof.z = z;
    prof.p = lock.profile();
    if (origin != "continuum") prof.err = lock.standard_error();  // noise-free sources: none
    fa.profile_file = out / ("profile_" + field.name + ".csv");
    // The blocks behind the errors, for block errors of what is fitted from P (granwave fit's
    // jackknife); written with the profiles, after the last field.
    const auto bfile = blocks_file_for(fa.profile_file);
    std::optional<ProfileBlocks> pb;
    if (prof.has_errors() && lock.blocks() >= 2) {
      pb.emplace();
      pb->meta = prof.meta;
      pb->z = z;
      for (std::size_t b = 0; b < lock.blocks(); ++b) {
        pb->p.push_back(lock.block_profile(b));
        pb->periods.push_back(static_cast<double>(lock.block_windows(b) / W));
      }
      fa.blocks_file = bfile;
    }
    pending_blocks.push_back(std::move(pb));
    summary["fields"][field.name] = {{"profile", fa.profile_file.string()},
                                     {"blocks", fa.blocks_file.string()},
                                     {"mode_power_fraction", fa.mode_power_fraction},
                                     {"k2_power_fraction", fa.k2_power_fraction},
                                     {"omega2_power_fraction", fa.omega2_power_fraction},
                                     {"response", response_json(fa.response, z)}};
    a.fields.push_back(std::move(fa));
  }
  // Every field analysed: the profiles and their blocks (a stale blocks file of an earlier
  // analysis would not match the new profile), the spectrum, and analysis.json last.
  for (std::size_t fi = 0; fi < a.fields.size(); ++fi) {
    const auto& fa = a.fields[fi];
    write_profile_csv(fa.profile_file, fa.profile);
    if (pending_blocks[fi]) {
      write_profile_blocks_csv(fa.blocks_file, *pending_blocks[fi]);
    } else {
      std::error_code ec;
      std::filesystem::remove(blocks_file_for(fa.profile_file), ec);
    }
  }
  nc(nc_close(ncid), tmp_spec, "close");
  ncid = -1;
  commit_file(tmp_spec, a.spectrum_file);
  a.summary_file = out / "analysis.json";
  write_file_atomic(a.summary_file, summary.dump(2) + "\n");
  return a;
}

}  // namespace granwave::fit
