// The driven run through LAMMPS' C library (dem.engine = "lammps"; docs/lammps.md). LAMMPS
// integrates; granwave gives it the packing, the contact law, the walls and the drive, and
// measures its state with the engines' FieldSampler, rank by rank: each rank bins its own
// atoms (their contacts found among its atoms and ghosts) and the cells' sums are added over
// the ranks, so no rank ever holds every particle.
#include "run_internal.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "granwave/core/atomic_file.hpp"
#include "granwave/core/checksum.hpp"
#include "granwave/dem/dump.hpp"
#include "granwave/core/errors.hpp"
#include "granwave/core/units.hpp"
#include "granwave/core/version.hpp"
#include "granwave/dem/measure.hpp"
#include "granwave/dem/packing_io.hpp"

#ifdef GRANWAVE_HAVE_LAMMPS
#define LAMMPS_LIB_MPI  // (else library.h declares no lammps_open)
#include <mpi.h>
#include <lammps/library.h>
#endif

namespace granwave::dem {

bool dem_checkpoint_exists(const Case& c, const std::filesystem::path& out) {
  return std::filesystem::exists(c.dem.engine == DemEngine::lammps ? out / "lammps" / "checkpoint.json"
                                                                   : out / "checkpoint.bin");
}

#ifndef GRANWAVE_HAVE_LAMMPS

int engine_rank(DemEngine) { return 0; }

namespace {
[[noreturn]] void not_built(const Case& c, const char* key) {
  throw InputError({{c.source, key, "\"lammps\"",
                     "this granwave was built without LAMMPS' library: install liblammps-dev "
                     "(scripts/install-deps.sh does) and build again (cmake finds it)"}});
}
}  // namespace

DemRunSummary run_dem_lammps(const Case& c, const Packing&, const std::filesystem::path&, const DemRunOptions&,
                             const Progress&) {
  not_built(c, "dem.engine");
}

Packing prepare_packing_lammps(const Case& c, const Progress&, const PrepareOptions&) {
  not_built(c, "preparation.engine");
}

#else

namespace {

// The log LAMMPS writes; a LAMMPS error (this Debian build has no exceptions) ends the
// process inside the library, and this says where to read why.
std::string g_lammps_log;
void say_where_lammps_stopped() {
  if (g_lammps_log.empty()) return;
  std::fprintf(stderr, "granwave: LAMMPS stopped the run; its log: %s\n", g_lammps_log.c_str());
  std::ifstream in(g_lammps_log);
  std::vector<std::string> tail;
  for (std::string line; std::getline(in, line);) {
    tail.push_back(line);
    if (tail.size() > 6) tail.erase(tail.begin());
  }
  for (const auto& l : tail) std::fprintf(stderr, "  %s\n", l.c_str());
}

// LAMMPS opened on a communicator with its log in a file and nothing on the screen, closed
// when this goes; while open, a LAMMPS error (which ends the process) says where the log is.
class LammpsSession {
 public:
  LammpsSession(const std::filesystem::path& log, MPI_Comm comm) {
    g_lammps_log = log.string();
    static bool registered = false;
    if (!registered) std::atexit(say_where_lammps_stopped), registered = true;
    std::vector<std::string> args{"granwave", "-log", g_lammps_log, "-screen", "none", "-nocite"};
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    lmp_ = lammps_open(static_cast<int>(argv.size()), argv.data(), comm, nullptr);
    if (!lmp_) throw RunError("LAMMPS did not start (its log: " + g_lammps_log + ")");
  }
  LammpsSession(const LammpsSession&) = delete;
  LammpsSession& operator=(const LammpsSession&) = delete;
  ~LammpsSession() {
    lammps_close(lmp_);
    g_lammps_log.clear();
  }
  [[nodiscard]] void* handle() const { return lmp_; }

 private:
  void* lmp_ = nullptr;
};

std::string num(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

// The contact law as LAMMPS' granular pair style gives it (types: 1 disks, 2 bottom wall, 3 top
// wall): one gamma_n per pair of types, the mean pair's (m_eff = 1/2) and a wall contact's
// (m_eff = 1, a mean disk); the own engine calibrates each pair from its own reduced mass
// (docs/lammps.md: what that changes in restitution). The clipped law is limit_damping.
// Tangential: linear_nohistory, dynamic friction without a spring. With the case's skin
// (c.dem.skin_d: a packing case's is the preparation's) and no pairs within the walls.
std::string contact_commands(const Case& c, const DemSettings& settings) {
  const auto& k = c.contact;
  const bool clipped = k.damping == DampingMode::clipped;
  const std::string law_tail = std::string(" damping mass_velocity") + (clipped ? " limit_damping" : "");
  std::ostringstream in;
  in << "pair_style granular\n"
     << "pair_coeff 1 1 hooke " << num(k.kn) << " " << num(settings.gamma_n_pair) << " tangential linear_nohistory "
     << num(k.gt_over_gn) << " " << num(k.mu) << law_tail << "\n"
     << "pair_coeff 1 2*3 hooke " << num(k.kn) << " " << num(settings.gamma_n_wall) << " tangential linear_nohistory "
     << num(k.wall_gt_over_gn) << " " << num(k.wall_mu) << law_tail << "\n"
     << "pair_coeff 2*3 2*3 hooke " << num(k.kn) << " " << num(settings.gamma_n_wall) << " tangential linear_nohistory "
     << num(k.wall_gt_over_gn) << " " << num(k.wall_mu) << law_tail << "\n"
     << "neighbor " << num(c.dem.skin_d) << " bin\n"
     << "neigh_modify delay 0 every 1 check yes exclude type 2 2 exclude type 3 3 exclude type 2 3\n";
  return in.str();
}

// Per local mobile atom, its contacts with every atom it touches (local or ghost: the ghosts
// are the periodic images and the neighbouring ranks' atoms, within LAMMPS' communication
// cutoff, which covers a contact): the spring's half energy k_n delta^2 / 4 and the spring
// force k_n delta. Each atom's own sums only, so each rank's are its atoms'. In 3 dimensions
// (a 2D run's z is 0: one layer of bins).
void contact_sums(std::size_t nlocal, std::size_t nall, double** x, const double* r, const int* type, double kn,
                  std::vector<double>& e, std::vector<double>& f) {
  e.assign(nlocal, 0.0);
  f.assign(nlocal, 0.0);
  if (nall == 0) return;
  double lo[3] = {x[0][0], x[0][1], x[0][2]}, hi[3] = {x[0][0], x[0][1], x[0][2]}, rmax = 0;
  for (std::size_t i = 0; i < nall; ++i) {
    for (int a = 0; a < 3; ++a) lo[a] = std::min(lo[a], x[i][a]), hi[a] = std::max(hi[a], x[i][a]);
    rmax = std::max(rmax, r[i]);
  }
  const double bin = std::max(2 * rmax, 1e-12);
  std::int64_t nb[3];
  for (int a = 0; a < 3; ++a) nb[a] = static_cast<std::int64_t>((hi[a] - lo[a]) / bin) + 1;
  std::vector<std::int64_t> head(static_cast<std::size_t>(nb[0] * nb[1] * nb[2]), -1), next(nall, -1), bins(3 * nall);
  for (std::size_t i = 0; i < nall; ++i) {
    for (int a = 0; a < 3; ++a)
      bins[3 * i + a] = std::min<std::int64_t>(nb[a] - 1, static_cast<std::int64_t>((x[i][a] - lo[a]) / bin));
    const auto b = static_cast<std::size_t>((bins[3 * i + 2] * nb[1] + bins[3 * i + 1]) * nb[0] + bins[3 * i]);
    next[i] = head[b];
    head[b] = static_cast<std::int64_t>(i);
  }
  for (std::size_t i = 0; i < nlocal; ++i) {
    if (type[i] != 1) continue;
    for (std::int64_t dk = -1; dk <= 1; ++dk)
      for (std::int64_t dj = -1; dj <= 1; ++dj)
        for (std::int64_t di = -1; di <= 1; ++di) {
          const std::int64_t a = bins[3 * i] + di, b = bins[3 * i + 1] + dj, cz = bins[3 * i + 2] + dk;
          if (a < 0 || a >= nb[0] || b < 0 || b >= nb[1] || cz < 0 || cz >= nb[2]) continue;
          for (std::int64_t j = head[static_cast<std::size_t>((cz * nb[1] + b) * nb[0] + a)]; j >= 0;
               j = next[static_cast<std::size_t>(j)]) {
            const auto u = static_cast<std::size_t>(j);
            if (u == i) continue;
            const double dx = x[i][0] - x[u][0], dy = x[i][1] - x[u][1], dz = x[i][2] - x[u][2], reach = r[i] + r[u];
            const double d2 = dx * dx + dy * dy + dz * dz;
            if (d2 >= reach * reach) continue;
            const double delta = reach - std::sqrt(d2);
            e[i] += 0.25 * kn * delta * delta;
            f[i] += kn * delta;
          }
        }
  }
}

// The geometry's commands: a strip (2D in LAMMPS' x-y, its y granwave's z) or a slab (3D: x and
// y periodic, z wall-normal), with the integrator of disks or of spheres.
struct Geometry {
  bool slab;
  [[nodiscard]] std::string header() const {
    return slab ? "units lj\ndimension 3\natom_style sphere\nboundary p p f\ncomm_modify vel yes\n"
                : "units lj\ndimension 2\natom_style sphere\nboundary p f p\ncomm_modify vel yes\n";
  }
  [[nodiscard]] std::string integrator() const {
    return slab ? "fix integ sys nve/sphere\n" : "fix integ sys nve/sphere disc\n";
  }
  [[nodiscard]] std::string plane() const { return slab ? "" : "fix e2d all enforce2d\n"; }
  // fix move's six variables (displacement, velocity) with the wall-normal ones given.
  [[nodiscard]] std::string move(const std::string& dn, const std::string& vn) const {
    return slab ? "v_zero v_zero " + dn + " v_zero v_zero " + vn : "v_zero " + dn + " NULL v_zero " + vn + " NULL";
  }
  [[nodiscard]] int normal() const { return slab ? 2 : 1; }  // LAMMPS' wall-normal coordinate
};

void finalize_mpi() {
  int done = 0;
  MPI_Finalized(&done);
  if (!done) MPI_Finalize();
}

}  // namespace

int engine_rank(DemEngine engine) {
  if (engine != DemEngine::lammps) return 0;
  int on = 0;
  MPI_Initialized(&on);
  if (!on) {  // (granwave dem or prepare, alone or under mpiexec; granwave run has PETSc's)
    MPI_Init(nullptr, nullptr);
    std::atexit(finalize_mpi);
  }
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  return rank;
}

DemRunSummary run_dem_lammps(const Case& c, const Packing& packing, const std::filesystem::path& out,
                             const DemRunOptions& opt, const Progress& progress) {
  using clock = std::chrono::steady_clock;
  const auto settings = dem_settings(c, packing);
  check_dem_run(c, packing, settings);
  const std::int64_t total_steps = dem_total_steps(c, settings, opt);
  const int rank = engine_rank(c.dem.engine);
  int ranks = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &ranks);
  const bool root = rank == 0;
  const auto dir = out / "lammps";
  // The run's record while under way (rank 0's): frames.bin, the window means so far as the own
  // engine writes them; at each checkpoint LAMMPS' restart file, then lammps/checkpoint.json
  // (the case's digest, the step, the windows and their CRC-32), written last, so that a
  // checkpoint it names is whole.
  const auto frames_file = out / "frames.bin", ckpt_file = dir / "checkpoint.json", restart_file = dir / "restart.bin";
  const std::string digest = case_digest(c);
  std::int64_t start_step = 0, written = 0;
  std::uint32_t frames_crc = 0;
  const std::size_t frame_values = FieldSampler::specs().size() * static_cast<std::size_t>(c.sampling.nx * c.sampling.nz);
  const std::size_t record_bytes = (2 + frame_values) * sizeof(double);
  if (opt.resume) {
    // Every rank reads the small record; rank 0 checks frames.bin against it.
    nlohmann::json ck;
    try {
      std::ifstream f(ckpt_file);
      if (!f) throw InputError({{ckpt_file.string(), "", "", "no checkpoint to resume from (run without --resume)"}});
      ck = nlohmann::json::parse(f);
    } catch (const nlohmann::json::exception&) {
      throw InputError({{ckpt_file.string(), "", "", "is not a checkpoint record: run without --resume"}});
    }
    if (ck.value("case_digest", "") != digest)
      throw InputError({{ckpt_file.string(), "case_digest", ck.value("case_digest", ""), "was written for a different case; resume with the same case file"}});
    start_step = ck.at("step").get<std::int64_t>();
    written = ck.at("windows").get<std::int64_t>();
    frames_crc = ck.at("frames_crc").get<std::uint32_t>();
    if (start_step > total_steps || written != start_step / settings.steps_per_window)
      throw InputError({{ckpt_file.string(), "step", std::to_string(start_step), "must be a whole number of windows, at most the run's " +
                                                                                   std::to_string(total_steps) + " steps; run without --resume"}});
    if (root) {
      std::ifstream fin(frames_file, std::ios::binary);
      std::vector<char> rec(record_bytes);
      std::uint32_t crc = 0;
      for (std::int64_t wi = 0; wi < written && fin; ++wi) {
        fin.read(rec.data(), static_cast<std::streamsize>(record_bytes));
        crc = crc32(rec.data(), record_bytes, crc);
      }
      if (!fin || crc != frames_crc)
        throw InputError({{frames_file.string(), "", "", "does not hold the checkpoint's windows as written (CRC-32): run without --resume"}});
      fin.close();
      std::filesystem::resize_file(frames_file, static_cast<std::uintmax_t>(written) * record_bytes);
    }
  } else if (root) {
    std::filesystem::create_directories(dir);
    write_resolved_case(c, out);
    write_lammps_data(dir / "packing.data", packing);
    write_packing(out / "packing.gwp", packing);
    std::ofstream(frames_file, std::ios::binary | std::ios::trunc);
    std::error_code ec;
    std::filesystem::remove(ckpt_file, ec);
    std::filesystem::remove(restart_file, ec);
  }
  MPI_Barrier(MPI_COMM_WORLD);

  const LammpsSession session(dir / "log.lammps", MPI_COMM_WORLD);
  void* lmp = session.handle();

  // The contact law: LAMMPS' hooke normal force with mass_velocity damping, F = k_n delta +
  // gamma_n m_eff v_n (contact_commands).
  const auto& k = c.contact;
  const Geometry geo{packing.is_slab()};
  const double dt = settings.params.dt;
  // (k = 0: a flat piston, as the own engine drives it)
  const std::string shape = settings.k == 0 ? std::string("1.0") : "sin(" + num(settings.k) + "*x)";
  std::ostringstream in;
  // A resumed run reads LAMMPS' restart (atoms, their velocities, the step, the groups and
  // fix move's reference positions) and is given everything else again, under the same IDs.
  if (opt.resume)
    in << "read_restart " << restart_file.string() << "\ncomm_modify vel yes\n";
  else
    in << geo.header() << "read_data " << (dir / "packing.data").string() << "\n";
  in
     << "group sys type 1\ngroup bot type 2\ngroup walls type 2 3\n"
     << contact_commands(c, settings)
     << "timestep " << num(dt) << "\n"
     << geo.integrator()
     << "fix frz walls freeze\n"

     // The drive: the bottom row at y0 + A sin(omega t) sin(k x), t from step 0, with the
     // matching velocity, which the damping sees.
     << "variable tt equal step*dt\nvariable zero atom 0.0\n"
     << "variable dyb atom " << num(settings.amplitude) << "*sin(" << num(settings.omega) << "*v_tt)*" << shape << "\n"
     << "variable vyb atom " << num(settings.amplitude * settings.omega) << "*cos(" << num(settings.omega) << "*v_tt)*" << shape << "\n"
     << "fix drive bot move variable " << geo.move("v_dyb", "v_vyb") << "\n"
     // The walls' velocities, which the damping sees from the first force evaluation on: the
     // drive's at step 0 (as the own engine prescribes them), or the restart's.
     << (opt.resume ? "" : std::string("velocity walls set 0.0 0.0 0.0\nvelocity bot set ") +
                                 (geo.slab ? "v_zero v_zero v_vyb\n" : "v_zero v_vyb NULL\n"))
     << geo.plane()
     // The contact stress moment per atom: stress/atom is -sum_j (1/2) r_ij (x) F_ij over the
     // pair forces (tangential and damping included), tallied on the sampling steps because
     // ave/atom asks for it there, also on a setup's step (store/state does not, and a run's
     // setup on a sampling step then stops LAMMPS: "Per-atom virial was not tallied").
     << "compute sa all stress/atom NULL pair\n"
     // (xx, the wall-normal component and the shear between them: 2D's xx yy xy, 3D's xx zz xz)
     << "fix sst all ave/atom 1 1 " << settings.sample_interval << (geo.slab ? " c_sa[1] c_sa[3] c_sa[5]\n" : " c_sa[1] c_sa[2] c_sa[4]\n")
     << "thermo 0\n";
  // dem.dump_interval: LAMMPS' own dump, the columns of granwave's (dump.cpp), from step 0
  // (plain text: one file, as LAMMPS writes it).
  // (A resumed run's dump is a file of its own, from its first step.)
  if (c.dem.dump_interval > 0) {
    if (root) std::filesystem::create_directories(out / "dump");
    char name[64];
    std::snprintf(name, sizeof name, "dump_%012lld.lammpstrj", static_cast<long long>(start_step));
    if (root && !opt.resume) std::filesystem::remove_all(out / "dump"), std::filesystem::create_directories(out / "dump");
    if (root && opt.resume) {
      // The segments so far end before the checkpoint's step, whose frame the resumed run
      // writes first; a segment begun after it (an earlier resume's) goes.
      remove_dumps_after(out / "dump", start_step);
      for (const auto& entry : std::filesystem::directory_iterator(out / "dump")) truncate_dump_at(entry.path(), start_step);
    }
    MPI_Barrier(MPI_COMM_WORLD);
    in << "dump gwd all custom " << c.dem.dump_interval << " " << (out / "dump" / name).string()
       << (geo.slab ? " id type radius x y z vx vy vz omegax omegay omegaz mass\n" : " id type radius x y vx vy omegaz mass\n")
       << "dump_modify gwd sort id format float %.17g\n";
  }
  in << "run 0 post no\n";
  lammps_commands_string(lmp, in.str().c_str());

  const std::size_t nx = static_cast<std::size_t>(c.sampling.nx), nz = static_cast<std::size_t>(c.sampling.nz);
  FieldSampler sampler(nx, nz, packing.width, packing.z_bot + 0.5, packing.z_top - 0.5);
  const std::int64_t windows_total = total_steps / settings.steps_per_window;
  const FieldsLayout lay = dem_fields_layout(c, packing, settings, windows_total);
  const Units u(c.system.diameter_mm, c.system.width_d, c.drive.reference_frequency_hz);
  const double tm = u.model_time_per_tau();
  const std::int64_t W = c.sampling.windows_per_period, si = settings.sample_interval;
  const auto fields_file = out / "fields.nc";
  std::ofstream frames_out;
  if (root) frames_out.open(frames_file, std::ios::binary | std::ios::app);
  const std::int64_t ckpt_every = c.dem.checkpoint_periods * settings.steps_per_period;
  const auto checkpoint = [&](std::int64_t step) {
    // LAMMPS writes its restart (a collective command), rank 0 renames it into place, then the
    // record that names it.
    lammps_command(lmp, ("write_restart " + (dir / "restart.part").string()).c_str());
    if (root) {
      frames_out.flush();
      std::filesystem::rename(dir / "restart.part", restart_file);
      write_file_atomic(ckpt_file, nlohmann::json{{"case_digest", digest}, {"step", step}, {"windows", written},
                                                  {"frames_crc", frames_crc}, {"restart", restart_file.string()}}.dump(2) + "\n");
    }
    MPI_Barrier(MPI_COMM_WORLD);
  };

  std::vector<double> px, pz, inv_m, e, kin, f, sxx, sxz, szz;
  std::vector<std::vector<double>> frames;
  std::vector<const double*> ptrs;
  const auto reduce = [](std::vector<double>& sums) {
    MPI_Allreduce(MPI_IN_PLACE, sums.data(), static_cast<int>(sums.size()), MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
  };
  const double L = packing.width;
  const auto t0 = clock::now();
  // Chunks of one sampling interval, LAMMPS' setup (a neighbour rebuild and a force evaluation)
  // at the start of each window only. A checkpoint's write_restart re-initialises LAMMPS, and a
  // run after it without a setup would step from a state the setup has not made consistent (the
  // forces, the fixes' own); a resumed run starts with one. With one at every window start, an
  // uninterrupted run and one resumed at any window take the same steps, to the bit (for ~2 %
  // of the steps' time at 64 steps a window).
  const std::string chunk = "run " + std::to_string(si) + " pre no post no", setup_chunk = "run " + std::to_string(si) + " post no";
  // Each chunk prints a run's record (~75 kB a period at 4 steps a sample): the loop's records go
  // to a log of their own, begun again at every checkpoint, so that it holds the records since
  // the last one (where a LAMMPS error would be) and log.lammps the input, setup and end.
  const std::string main_log = g_lammps_log, loop_log = (dir / "log.loop.lammps").string();
  lammps_command(lmp, ("log " + loop_log).c_str());
  g_lammps_log = loop_log;
  bool fresh_setup = true;  // (the run 0 above made it)
  for (std::int64_t s = start_step + si; s <= total_steps; s += si) {
    lammps_command(lmp, (fresh_setup ? chunk : setup_chunk).c_str());
    fresh_setup = true;
    const auto nlocal = static_cast<std::size_t>(lammps_extract_setting(lmp, "nlocal"));
    const auto nall = nlocal + static_cast<std::size_t>(lammps_extract_setting(lmp, "nghost"));
    auto** x = static_cast<double**>(lammps_extract_atom(lmp, "x"));
    auto** v = static_cast<double**>(lammps_extract_atom(lmp, "v"));
    auto** w = static_cast<double**>(lammps_extract_atom(lmp, "omega"));
    const auto* r = static_cast<const double*>(lammps_extract_atom(lmp, "radius"));
    const auto* m = static_cast<const double*>(lammps_extract_atom(lmp, "rmass"));
    const auto* type = static_cast<const int*>(lammps_extract_atom(lmp, "type"));
    auto** st = static_cast<double**>(lammps_extract_fix(lmp, "sst", LMP_STYLE_ATOM, LMP_TYPE_ARRAY, 0, 0));
    if (!x || !v || !w || !r || !m || !type || !st) throw RunError("LAMMPS gave no per-atom arrays (its log: " + g_lammps_log + ")");
    contact_sums(nlocal, nall, x, r, type, k.kn, e, f);
    px.resize(nlocal), pz.resize(nlocal), inv_m.resize(nlocal), kin.resize(nlocal);
    sxx.resize(nlocal), sxz.resize(nlocal), szz.resize(nlocal);
    // A slab's cells are columns through its depth: the stress moments per unit depth make
    // the cells' stress per volume (the sampler divides by the cell's area in x-z).
    const double per_depth = geo.slab ? 1.0 / packing.depth : 1.0;
    for (std::size_t i = 0; i < nlocal; ++i) {
      px[i] = wrap_periodic(x[i][0], L);
      pz[i] = x[i][geo.normal()];
      const bool mobile = type[i] == 1;
      inv_m[i] = mobile ? 1.0 / m[i] : 0.0;
      const double v2 = v[i][0] * v[i][0] + v[i][1] * v[i][1] + v[i][2] * v[i][2];
      // I = m R^2 / 2 for a disk (fix nve/sphere disc), 2 m R^2 / 5 for a sphere
      const double spin = geo.slab ? 0.2 * m[i] * r[i] * r[i] * (w[i][0] * w[i][0] + w[i][1] * w[i][1] + w[i][2] * w[i][2])
                                   : 0.25 * m[i] * r[i] * r[i] * w[i][2] * w[i][2];
      kin[i] = mobile ? 0.5 * m[i] * v2 + spin : 0.0;
      sxx[i] = -st[i][0] * per_depth;
      szz[i] = -st[i][1] * per_depth;
      sxz[i] = -st[i][2] * per_depth;
    }
    const ParticleValues pv{nlocal, px.data(), pz.data(), inv_m.data(), e.data(), kin.data(), f.data(), sxx.data(), sxz.data(), szz.data()};
    sampler.sample(pv, 1.0, reduce);
    if (s % settings.steps_per_window == 0) {
      sampler.finish_window(frames);
      if (root) {
        const double w0 = static_cast<double>(written) * settings.period / static_cast<double>(W);
        const double bounds[2] = {w0 * tm, (w0 + settings.period / static_cast<double>(W)) * tm};
        frames_out.write(reinterpret_cast<const char*>(bounds), sizeof bounds);
        frames_crc = crc32(bounds, sizeof bounds, frames_crc);
        for (const auto& fr : frames) {
          frames_out.write(reinterpret_cast<const char*>(fr.data()), static_cast<std::streamsize>(fr.size() * sizeof(double)));
          frames_crc = crc32(fr.data(), fr.size() * sizeof(double), frames_crc);
        }
        if (!frames_out.flush()) throw RunError("write failed for " + frames_file.string() + " (a full disk?)");
      }
      ++written;
      int go = progress ? static_cast<int>(progress(static_cast<double>(s) / static_cast<double>(total_steps))) : 1;
      MPI_Bcast(&go, 1, MPI_INT, 0, MPI_COMM_WORLD);  // every rank stops together
      if (!go || (ckpt_every > 0 && s % ckpt_every == 0 && s < total_steps)) {
        checkpoint(s);
        lammps_command(lmp, ("log " + loop_log).c_str());
      }
      fresh_setup = false;
      if (!go)
        throw RunError("interrupted at step " + std::to_string(s) + "; a checkpoint is in " + ckpt_file.string() +
                       ": continue with --resume");
    }
  }
  frames_out.close();
  const double wall = std::chrono::duration<double>(clock::now() - t0).count();
  lammps_command(lmp, ("log " + main_log + " append").c_str());
  g_lammps_log = main_log;
  lammps_command(lmp, ("write_data " + (dir / "final.data").string()).c_str());
  const double nmobile = static_cast<double>(packing.mobile_count());
  DemRunSummary sum;
  sum.particles = packing.mobile_count();
  sum.steps = total_steps;
  sum.windows = written;
  sum.resumed_at_step = start_step;
  sum.wall_seconds = wall;
  sum.particle_steps_per_second = wall > 0 ? nmobile * static_cast<double>(total_steps - start_step) / wall : 0;
  sum.settings = settings;
  if (root) {
    // fields.nc from frames.bin, then dem.json; the record of the run under way goes last.
    FieldsWriter writer(fields_file, lay);
    std::ifstream fin(frames_file, std::ios::binary);
    std::vector<double> rec(2 + frame_values);
    for (std::int64_t wi = 0; wi < written; ++wi) {
      fin.read(reinterpret_cast<char*>(rec.data()), static_cast<std::streamsize>(rec.size() * sizeof(double)));
      if (!fin) throw RunError(frames_file.string() + ": truncated at window " + std::to_string(wi));
      ptrs.clear();
      for (std::size_t fi = 0; fi < FieldSampler::specs().size(); ++fi) ptrs.push_back(rec.data() + 2 + fi * nx * nz);
      writer.append(rec[0], rec[1], ptrs);
    }
    writer.close();
    nlohmann::json j{{"engine", "lammps"}, {"lammps_version", lammps_version(lmp)}, {"ranks", ranks}, {"resumed_at_step", start_step},
                     {"dimension", packing.dimension()},
                     {"particles", sum.particles}, {"steps", sum.steps}, {"windows", sum.windows},
                     {"wall_seconds", wall}, {"particle_steps_per_second", sum.particle_steps_per_second},
                     {"dt", dt}, {"period_tau", settings.period}, {"steps_per_period", settings.steps_per_period}, {"sample_interval", settings.sample_interval},
                     {"omega_tau", settings.omega}, {"gamma_n_pair", settings.gamma_n_pair}, {"gamma_n_wall", settings.gamma_n_wall},
                     {"damping", std::string(to_string(k.damping))}, {"lammps_log", g_lammps_log},
                     {"final_state", (dir / "final.data").string()}, {"version", version_string()}};
    write_file_atomic(out / "dem.json", j.dump(2) + "\n");
    std::error_code ec;
    for (const auto& done : {frames_file, ckpt_file, restart_file}) std::filesystem::remove(done, ec);
  }
  return sum;
}

Packing prepare_packing_lammps(const Case& c, const Progress& progress, const PrepareOptions& opt) {
  if (c.preparation.relaxation == Relaxation::fire)
    throw InputError({{c.source, "preparation.relaxation", "\"fire\"",
                       "is granwave's own engine's; with preparation.engine = \"lammps\" the relaxation is free (\"dynamics\")"}});
  if (opt.resume)
    throw InputError({{c.source, "preparation.engine", "\"lammps\"",
                       "keeps no preparation checkpoints: prepare again without --resume"}});
  if (opt.lammps_dir.empty()) throw RunError("the LAMMPS preparation was given no folder for its files");
  engine_rank(DemEngine::lammps);  // MPI started, if nothing has
  MPI_Comm comm = opt.lammps_world ? MPI_COMM_WORLD : MPI_COMM_SELF;
  int rank = 0;
  MPI_Comm_rank(comm, &rank);
  const bool root = rank == 0;
  auto [p, z_target] = starting_packing(c);
  const auto settings = dem_settings(c, p);
  const double dt = settings.params.dt, speed = c.preparation.compression_speed_d, travel = p.z_top - z_target;
  const auto N = static_cast<double>(p.mobile_count());
  // The own engine's schedule: the top wall at the compression speed until it reaches the
  // target, over the same number of steps, then free relaxation in chunks of 1000 steps until
  // one ends below relax_ke (translational kinetic energy per disk) or max_relax_time is used.
  const auto compress_steps = static_cast<std::int64_t>(std::ceil(travel / speed / dt)) + 1;
  const auto relax_max = static_cast<std::int64_t>(c.preparation.max_relax_time / dt);
  const std::int64_t chunk = 1000;
  const auto& dir = opt.lammps_dir;
  if (root) {
    std::filesystem::create_directories(dir);
    write_lammps_data(dir / "start.data", p);
  }
  MPI_Barrier(comm);
  const LammpsSession session(dir / "log.lammps", comm);
  void* lmp = session.handle();
  const Geometry geo{p.is_slab()};
  std::ostringstream in;
  in << geo.header()
     << "read_data " << (dir / "start.data").string() << "\n"
     << "group sys type 1\ngroup top type 3\n"
     << contact_commands(c, settings)
     << "timestep " << num(dt) << "\n"
     << geo.integrator()
     // The top wall down at the compression speed, stopped at the target (the bottom one, not
     // integrated, stays where it is).
     << "variable tt equal step*dt\nvariable zero equal 0.0\n"
     // (comparisons are 1 or 0 in LAMMPS' formulas; this Debian LAMMPS has no ternary())
     << "variable moving equal " << num(speed) << "*v_tt<" << num(travel) << "\n"
     << "variable dzt equal -" << num(speed) << "*v_tt*v_moving-" << num(travel) << "*(1-v_moving)\n"
     << "variable vzt equal -" << num(speed) << "*v_moving\n"
     << "fix mv top move variable " << geo.move("v_dzt", "v_vzt") << "\n"
     << geo.plane()
     << "compute kt sys ke\n"
     // A slab's pressure and contacts, which the own engine (2D) cannot measure: the
     // particles' force on the top wall (fix move leaves its atoms' forces as the pair style
     // made them) and the contacts of each sphere, walls' included.
     << (geo.slab ? "compute ftop top reduce sum fz\ncompute cn sys contact/atom\ncompute cnsum sys reduce sum c_cn\n" : "")
     << "thermo_style custom step c_kt\nthermo " << chunk << "\n"
     << "run 0 post no\n";
  lammps_commands_string(lmp, in.str().c_str());
  auto go_on = [&](double fraction) {
    int go = progress ? static_cast<int>(progress(fraction)) : 1;
    MPI_Bcast(&go, 1, MPI_INT, 0, comm);  // every rank stops together
    if (!go)
      throw RunError("preparation interrupted; the LAMMPS preparation keeps no checkpoints: prepare again");
  };
  const std::string run_chunk = "run " + std::to_string(chunk) + " pre no post no";
  for (std::int64_t st = 0; st < compress_steps; st += chunk) {
    const std::int64_t n = std::min(chunk, compress_steps - st);
    lammps_command(lmp, ("run " + std::to_string(n) + " pre no post no").c_str());
    go_on(0.5 * static_cast<double>(st + n) / static_cast<double>(compress_steps));
  }
  auto kinetic = [&] {
    const auto* ke = static_cast<const double*>(lammps_extract_compute(lmp, "kt", LMP_STYLE_GLOBAL, LMP_TYPE_SCALAR));
    if (!ke) throw RunError("LAMMPS gave no kinetic energy (its log: " + g_lammps_log + ")");
    return *ke / N;
  };
  std::int64_t relaxed = 0;
  double ke = kinetic();
  const double ke_start = ke, thr = c.preparation.relax_ke;
  double shown = 0;
  while (ke > thr && relaxed < relax_max) {
    lammps_command(lmp, run_chunk.c_str());
    relaxed += chunk;
    ke = kinetic();
    const double by_time = static_cast<double>(relaxed) / static_cast<double>(relax_max);
    const double by_ke = ke_start > thr && ke > 0 ? std::log(ke_start / ke) / std::log(ke_start / thr) : 0.0;
    shown = std::max(shown, std::clamp(std::max(by_time, by_ke), 0.0, 0.999));
    if (ke > thr) go_on(0.5 + 0.5 * shown);
  }
  if (ke > thr)
    throw RunError("relaxation did not reach preparation.relax_ke = " + num(thr) + " (translational kinetic energy per disk " +
                   num(ke) + " after " + num(c.preparation.max_relax_time) + " tau, LAMMPS); raise preparation.max_relax_time");
  // The state back, by atom id (the data file's ids are the packing's order plus one).
  const auto natoms = static_cast<std::size_t>(lammps_get_natoms(lmp));
  if (natoms != p.size()) throw RunError("LAMMPS holds " + std::to_string(natoms) + " atoms, the packing " + std::to_string(p.size()));
  std::vector<double> xs(3 * natoms), vs(3 * natoms), ws(3 * natoms);
  lammps_gather_atoms(lmp, const_cast<char*>("x"), 1, 3, xs.data());
  lammps_gather_atoms(lmp, const_cast<char*>("v"), 1, 3, vs.data());
  lammps_gather_atoms(lmp, const_cast<char*>("omega"), 1, 3, ws.data());
  Packing out = p;
  const double L = p.width;
  for (std::size_t i = 0; i < natoms; ++i) {
    out.x[i] = wrap_periodic(xs[3 * i], L);
    if (geo.slab) {
      out.y[i] = wrap_periodic(xs[3 * i + 1], p.depth);
      out.z[i] = xs[3 * i + 2];
      out.vx[i] = vs[3 * i], out.vy[i] = vs[3 * i + 1], out.vz[i] = vs[3 * i + 2];
      out.wx[i] = ws[3 * i], out.w[i] = ws[3 * i + 1], out.wz[i] = ws[3 * i + 2];
    } else {
      out.z[i] = xs[3 * i + 1];
      out.vx[i] = vs[3 * i];
      out.vz[i] = vs[3 * i + 1];
      out.w[i] = ws[3 * i + 2];
    }
    if (out.species[i] == kTopWall) out.z[i] = z_target;  // (the move's end, without its round-off)
  }
  out.seed = c.system.seed;
  out.z_top = z_target;
  out.volume_fraction = out.packing_fraction();
  if (geo.slab) {
    auto scalar = [&](const char* id) {
      const auto* v = static_cast<const double*>(lammps_extract_compute(lmp, id, LMP_STYLE_GLOBAL, LMP_TYPE_SCALAR));
      if (!v) throw RunError(std::string("LAMMPS gave no ") + id + " (its log: " + g_lammps_log + ")");
      return *v;
    };
    out.pressure = scalar("ftop") / (L * p.depth);  // force per area of the wall
    out.mean_contacts = scalar("cnsum") / N;
    out.kinetic_per_disk = ke;
  } else {
    // (The start carries no pressure or contacts, so these are measured: under the same law,
    // by the own engine's force evaluation.)
    measure_packing(out, c);
  }
  out.compression_steps = compress_steps;
  out.relaxation_steps = relaxed;
  out.preparation_dt = dt;
  return out;
}

#endif

}  // namespace granwave::dem
