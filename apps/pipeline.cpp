// `granwave run` and `granwave report` (see pipeline.hpp).
#include "pipeline.hpp"

#include <omp.h>
#include <fcntl.h>
#include <mpi.h>
#include <signal.h>
#include <spawn.h>
#include <unistd.h>
#include <sys/stat.h>
#include <sys/wait.h>

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <ctime>

#include <algorithm>
#include <map>
#include <set>
#include <chrono>
#include <cmath>
#include <optional>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "fit_json.hpp"
#include "fitting.hpp"
#include "study_results.hpp"
#include "granwave/core/lock.hpp"
#include "granwave/core/resources.hpp"
#include "granwave/core/study.hpp"
#include "granwave/continuum/run.hpp"
#include "granwave/core/atomic_file.hpp"
#include "granwave/core/case.hpp"
#include "granwave/core/errors.hpp"
#include "granwave/core/format.hpp"
#include "granwave/core/profile.hpp"
#include "granwave/core/version.hpp"
#include "granwave/dem/packing_io.hpp"
#include "granwave/dem/run.hpp"
#include "granwave/fit/analyse.hpp"
#include "granwave/fit/derived.hpp"
#include "granwave/fit/ensemble.hpp"
#include "granwave/fit/profile_fit.hpp"
#include "progress.hpp"
#include "run_log.hpp"

namespace granwave::app {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

using clock_type = std::chrono::steady_clock;

json read_json(const fs::path& file) {
  std::ifstream in(file);
  if (!in) throw RunError("cannot read " + file.string());
  try {
    return json::parse(in);
  } catch (const std::exception& e) {
    throw RunError(file.string() + ": not valid JSON (" + e.what() + ")");
  }
}

bool stage_done(const fs::path& dir, const std::string& hash) {
  const auto f = dir / "stage.json";
  if (!fs::exists(f)) return false;
  try {
    return read_json(f).value("case_hash", "") == hash;
  } catch (const std::exception&) {
    return false;
  }
}

void mark_done(const fs::path& dir, const std::string& stage, const std::string& hash, double seconds) {
  write_file_atomic(dir / "stage.json", json{{"stage", stage}, {"case_hash", hash}, {"wall_seconds", seconds},
                                             {"version", version_string()}}.dump(2) + "\n");
}

double seconds_since(clock_type::time_point t0) {
  return std::chrono::duration<double>(clock_type::now() - t0).count();
}

fs::path default_cache() {
  if (const char* e = std::getenv("GRANWAVE_CACHE"); e && *e) return e;
  if (const char* x = std::getenv("XDG_CACHE_HOME"); x && *x) return fs::path(x) / "granwave" / "packings";
  if (const char* h = std::getenv("HOME"); h && *h) return fs::path(h) / ".cache" / "granwave" / "packings";
  return fs::path(".granwave-cache") / "packings";
}



// The points of a profile that enter the fits: z at least the case's wall_margin_d from each wall.
fit::ProfileData fit_points(const Case& c, const fs::path& file, fit::Model m) {
  return granwave::app::fit_points(read_profile_csv(file), file.string(), c.fit.wall_margin_d, c.system.width_d, m);
}

// The fits of the E and T profiles of an analysis, both models each.
struct FieldFits {
  ProfileFits e, t;
};
FieldFits fit_fields(const Case& c, const fs::path& an_dir) {
  auto fit_field = [&](const std::string& field) {
    const auto pfile = an_dir / ("profile_" + field + ".csv");
    const auto bfile = blocks_file_for(pfile);
    const auto prof = read_profile_csv(pfile);
    // The DEM's analysis writes the blocks beside the profile (the continuum's has none).
    const auto blocks = fs::exists(bfile) ? std::optional(read_matching_blocks(bfile.string(), prof, pfile.string()))
                                          : std::nullopt;
    return fit_both_models(prof, pfile.string(), blocks, bfile.string(), c.fit.wall_margin_d, c.system.width_d);
  };
  return {fit_field("E"), fit_field("T")};
}

// fit.json: per field and model the fit (fit_json) with its jackknife, and the preferred model.
json fits_json(const FieldFits& fits, const Case& c, const fit::Reference& ref) {
  json j;
  for (const auto& [field, pf] : {std::pair<std::string, const ProfileFits&>{"E", fits.e}, {"T", fits.t}}) {
    for (const auto m : {fit::Model::plane, fit::Model::two_wave}) {
      const ModelFit& mf = pf.of(m);
      auto& e = j[field][std::string(to_string(m))];
      e = fit_json(mf.fit, mf.data, ref);
      if (mf.blocks) e["block_errors"] = block_errors_json(*mf.blocks, pf.blocks_file);
    }
    j[field]["preferred"] = std::string(to_string(pf.preferred));
  }
  j["primary"] = {{"field", "E"}, {"model", std::string(to_string(c.fit.model))}};
  j["wall_margin_d"] = c.fit.wall_margin_d;
  j["version"] = version_string();
  return j;
}

RunLog g_log;  // the run in progress: one at a time in a process

void say(const std::string& name, const std::string& what) {
  std::fprintf(stderr, "granwave run [%s]: %s\n", name.c_str(), what.c_str());
  if (g_log.mirrors()) g_log.line(what);
}

// A study spread over MPI ranks: each run is one rank's alone, its continuum solve too.
bool g_one_rank_runs = false;

// One case under mpiexec with the LAMMPS engine: rank 0 runs the case as it would alone; the
// other ranks (the followers) take part in its driven DEM only, LAMMPS' domain decomposition,
// and are told by rank 0 what to run: an order is a kind, a resume flag and the packing's file
// (each rank reads it: the cache or the run's folder is on a shared file system, as for a
// study's shards). The followers wait for an order without spinning (a nonblocking broadcast
// polled every 20 ms), so that their cores stay free for rank 0's analysis, fit and continuum.
class RankFollowers {
 public:
  enum Kind : int { dem = 1, done = 2 };
  struct Order {
    int kind = done;
    int resume = 0;
    std::string packing;
  };
  // Rank 0: the followers join this DEM.
  void order_dem(const fs::path& packing, bool resume) { send({dem, resume ? 1 : 0, packing.string()}); }
  // Rank 0: the followers are let go; at most once.
  void release() {
    if (released_) return;
    released_ = true;
    send({done, 0, ""});
  }
  // A follower: the next order.
  static Order receive() {
    int head[3] = {0, 0, 0};
    bcast(head, 3, MPI_INT);
    Order o{head[0], head[1], std::string(static_cast<std::size_t>(head[2]), '\0')};
    if (head[2] > 0) bcast(o.packing.data(), head[2], MPI_CHAR);
    return o;
  }

 private:
  static void bcast(void* data, int count, MPI_Datatype type) {
    MPI_Request req;
    MPI_Ibcast(data, count, type, 0, MPI_COMM_WORLD, &req);
    for (int flag = 0; !flag;) {
      MPI_Test(&req, &flag, MPI_STATUS_IGNORE);
      if (!flag) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }
  static void send(Order o) {
    int head[3] = {o.kind, o.resume, static_cast<int>(o.packing.size())};
    bcast(head, 3, MPI_INT);
    if (head[2] > 0) bcast(o.packing.data(), head[2], MPI_CHAR);
  }
  bool released_ = false;
};
RankFollowers* g_followers = nullptr;  // rank 0's, while one case runs on several ranks

// A number the terminal shows without an error beside it: six digits (files keep all).
std::string short_number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

struct CaseOutcome {
  fs::path dir, e_profile;
  Case c;
  bool ok = true;
  bool missing = false;  // gathered (granwave report) before the run finished
  std::optional<fit::ProfileFit> primary;  // the E profile's fit with a (c, D), where it gave one
  std::optional<fit::BlockErrors> primary_blocks;  // its jackknife over the run's blocks
  std::string loop = "-";                          // the continuum loop's check: ok, off, skipped
  nlohmann::ordered_json stages = nlohmann::ordered_json::object();  // per stage, in order: ran (or kept), wall time
};

// The case's packing from the cache, prepared into it first if it is not there: one
// preparation per key (a second process that needs it waits on the key's lock for the first),
// continued from its checkpoint with resume.
struct CachedPacking {
  dem::Packing packing;
  fs::path file, continued_from;
  bool prepared = false;
};
CachedPacking cached_packing(const Case& c, const fs::path& cache, int threads, bool resume, const std::string& name) {
  CachedPacking out;
  const auto key = dem::packing_key(c);
  out.file = cache / (key + ".gwp");
  fs::create_directories(cache);
  const FileLock key_lock = FileLock::wait_exclusive(
      cache / (key + ".lock"),
      [&](long pid) {
        say(name, "waiting for granwave (pid " + std::to_string(pid) + "), which is preparing packing " + key);
      },
      [] { return !g_stop_requested; });
  if (fs::exists(out.file)) {
    out.packing = dem::read_packing(out.file);
    say(name, "packing " + out.file.string() + " (cached)");
    return out;
  }
  dem::PrepareOptions popt;
  popt.checkpoint = cache / (key + ".checkpoint");
  popt.resume = resume && fs::exists(popt.checkpoint);
  // preparation.engine = "lammps": on this process alone (under mpiexec a run's preparation is
  // rank 0's), its files beside the key's, removed once the packing is in the cache.
  popt.lammps_dir = cache / (key + ".lammps");
  popt.lammps_world = false;
  say(name, std::string(popt.resume ? "continuing the preparation of " : "preparing ") + "a packing of " +
                std::to_string(c.system.particles) + (c.system.dimension == 3 ? " spheres -> " : " disks -> ") + out.file.string());
  ProgressLine bar("prepare", "%", 100.0);
  out.packing = dem::prepare_packing(c, threads, [&](double f) { return bar(f); }, popt);
  bar(1.0);
  dem::write_packing(out.file, out.packing);
  dem::write_lammps_data(cache / (key + ".data"), out.packing);
  std::error_code ec;
  fs::remove_all(popt.lammps_dir, ec);
  out.prepared = true;
  if (popt.resume) out.continued_from = popt.checkpoint;
  say(name, "prepared: " + dem::describe_preparation(out.packing) + ", pressure " + short_number(out.packing.pressure) + (out.packing.is_slab() ? " m g/d^2" : " m g/d"));
  return out;
}

CaseOutcome run_one(const fs::path& case_file, Case case_read, const fs::path& dir, const RunOptions& opt,
                    int threads) {
  CaseOutcome out;
  out.dir = dir;
  out.c = std::move(case_read);
  const Case& c = out.c;
  const std::string name = case_file.stem().string();
  // Each stage depends on part of the case: a changed [fit] or [continuum] redoes neither the
  // DEM nor its analysis.
  Case dem_part = c, fit_part = c;
  dem_part.continuum = ContinuumOptions{};
  dem_part.fit = FitOptions{};
  fit_part.continuum = ContinuumOptions{};
  const std::string hash = case_digest(dem_part), fit_hash = case_digest(fit_part);
  fs::create_directories(dir);
  write_resolved_case(c, dir);
  json run = fs::exists(dir / "run.json") ? read_json(dir / "run.json") : json::object();
  run["case"] = fs::exists(case_file) ? fs::absolute(case_file).string() : c.source;  // (a study's run: its point)
  run["case_hash"] = case_digest(c);
  run["version"] = version_string();
  run["threads"] = threads;
  auto save_run = [&] { write_file_atomic(dir / "run.json", run.dump(2) + "\n"); };
  g_log.open(dir, c, threads, opt.resume);
  // What the run did with each stage (run.json "stages", the log, and the summary granwave
  // run ends with).
  auto stage = [&](const char* which, bool ran, double seconds) {
    run["stages"][which] = {{"ran", ran}, {"wall_seconds", seconds}};
    out.stages[which] = run["stages"][which];
    char b[96];
    std::snprintf(b, sizeof b, "stage %s: %s", which, ran ? "ran" : "kept (done before, or the cached packing)");
    g_log.line(ran ? std::string(b) + " in " + short_number(seconds) + " s" : std::string(b));
  };
  // The run's end: run.json with its outcome, then DIR/stage.json, which says the whole run is
  // finished for this case (what another process gathering a study looks for).
  const auto t_run = clock_type::now();
  auto finish_run = [&](const CaseOutcome& o) {
    run["ok"] = o.ok;
    run["loop"] = o.loop;
    save_run();
    mark_done(dir, "run", case_digest(c), seconds_since(t_run));
    g_log.line(std::string("finished: ") + (o.ok ? "ok" : "with a failed stage") + ", continuum loop " + o.loop +
               ", " + short_number(seconds_since(t_run)) + " s");
    g_log.close();
  };

  // 1. Packing: the cached one, or prepared and cached.
  const auto dem_dir = dir / "dem";
  dem::Packing packing;
  fs::path packing_file;  // where it was read from (what followers on other ranks read)
  auto t0 = clock_type::now();
  // What run.json says of the packing used: ν, and its pressure and contacts where known.
  auto record_packing = [&](bool pressure_known) {
    run["packing"]["volume_fraction"] = packing.volume_fraction;
    if (packing.is_slab()) {  // (its pressure: force per wall area, m g / d^2)
      run["packing"]["dimension"] = 3;
      run["packing"]["depth_d"] = packing.depth;
    }
    if (pressure_known) {
      run["packing"]["pressure"] = packing.pressure;
      run["packing"]["mean_contacts"] = packing.mean_contacts;
    }
  };
  if (!opt.packing.empty()) {
    packing = dem::read_any_packing(opt.packing);
    packing_file = opt.packing;
    const bool measured = dem::measure_packing(packing, c);  // a LAMMPS data file's, under the case's law
    stage("packing", false, seconds_since(t0));
    run["packing"] = {{"file", fs::absolute(opt.packing).string()}, {"source", "given"},
                      {"state", measured ? "measured under the case's contact law" : "as the file records it"}};
    record_packing(true);
    save_run();
  } else if (stage_done(dem_dir, hash) || (opt.resume && dem::dem_checkpoint_exists(c, dem_dir))) {
    packing_file = dem_dir / "packing.gwp";  // the run's own start
    packing = dem::read_packing(packing_file);
    stage("packing", false, seconds_since(t0));
  } else {
    const auto cache = opt.packing_cache.empty() ? default_cache() : opt.packing_cache;
    const auto key = dem::packing_key(c);
    const auto got = cached_packing(c, cache, threads, opt.resume, name);
    packing = got.packing;
    packing_file = got.file;
    if (!got.prepared) {
      stage("packing", false, seconds_since(t0));
      run["packing"] = {{"file", got.file.string()}, {"key", key}, {"source", "cache"}};
    } else {
      run["packing"] = {{"file", got.file.string()}, {"key", key}, {"source", "prepared"},
                        {"wall_seconds", seconds_since(t0)}};  // (the continued part's, if resumed)
      if (!got.continued_from.empty()) run["packing"]["continued_from"] = got.continued_from.string();
      stage("packing", true, seconds_since(t0));
    }
    record_packing(true);
    if (packing.compression_steps > 0) {  // granwave prepared it, now or for the cache
      run["packing"]["compression_steps"] = packing.compression_steps;
      run["packing"]["relaxation_steps"] = packing.relaxation_steps;
      run["packing"]["preparation_dt"] = packing.preparation_dt;
      if (packing.relaxation_dt > 0) run["packing"]["relaxation_dt"] = packing.relaxation_dt;
    }
    save_run();
  }

  // 2. Driven DEM.
  if (!stage_done(dem_dir, hash)) {
    t0 = clock_type::now();
    dem::DemRunOptions dopt;
    dopt.threads = threads;
    dopt.resume = opt.resume && dem::dem_checkpoint_exists(c, dem_dir);
    if (g_followers) g_followers->order_dem(packing_file, dopt.resume);
    const auto settings = dem::dem_settings(c, packing);
    say(name, std::string(dopt.resume ? "resuming" : "running") + " the DEM: " +
                  std::to_string(packing.mobile_count()) + (packing.is_slab() ? " spheres, " : " disks, ") + std::to_string(c.drive.periods) + " periods x " +
                  std::to_string(settings.steps_per_period) + " steps, " + std::to_string(threads) + " threads");
    ProgressLine bar("dem", "Mparticle-steps",
                     static_cast<double>(c.drive.periods * settings.steps_per_period) *
                         static_cast<double>(packing.mobile_count()) * 1e-6);
    const auto r = dem::run_dem(c, packing, dem_dir, dopt, [&](double f) { return bar(f); });
    run["dem"] = {{"wall_seconds", r.wall_seconds}, {"particle_steps_per_second", r.particle_steps_per_second},
                  {"steps", r.steps}, {"particles", r.particles}};
    // A resumed run's wall time and rate are of the part this process ran, from that step on.
    if (r.resumed_at_step > 0) run["dem"]["resumed_at_step"] = r.resumed_at_step;
    stage("dem", true, seconds_since(t0));
    save_run();
    mark_done(dem_dir, "dem", hash, seconds_since(t0));
  } else {
    stage("dem", false, 0);
  }

  // 3. Analysis of the DEM fields.
  const auto an_dir = dir / "analysis";
  if (!stage_done(an_dir, hash)) {
    t0 = clock_type::now();
    say(name, "analysing " + (dem_dir / "fields.nc").string());
    fit::analyse_fields(dem_dir / "fields.nc", an_dir, 0, -1, [] { return !g_stop_requested; });
    stage("analysis", true, seconds_since(t0));
    mark_done(an_dir, "analysis", hash, seconds_since(t0));
  } else {
    stage("analysis", false, 0);
  }
  // --drop-fields: the analysis holds all that the fit, the continuum loop and a study need;
  // the DEM fields (most of a run's bytes) go once it is made. The stages stay done (their
  // digests are of the case), so a rerun keeps them; only a changed DEM would make them again.
  if (opt.drop_fields && fs::exists(dem_dir / "fields.nc")) {
    fs::remove(dem_dir / "fields.nc");
    run["fields"] = "dem/fields.nc removed after the analysis (--drop-fields)";
    save_run();
  }
  out.e_profile = an_dir / "profile_E.csv";
  // A response mostly away from the drive frequency (analysis.json's "response"; docs/fit.md,
  // "The response spectrum"): said again on a resumed run, from the file.
  if (const auto a = read_json(an_dir / "analysis.json"); a.contains("fields"))
    for (const char* f : {"E", "T"})
      if (a["fields"].contains(f) && a["fields"][f].contains("response")) {
        const std::string w = a["fields"][f]["response"].value("warning", "");
        if (!w.empty()) say(name, std::string("warning: ") + f + ": " + w);
      }

  // 4. Fits: plane and two-wave, E and T (a fraction of a second: made again on a resumed
  // run, fit.json written when the stage is not done).
  const auto fit_dir = dir / "fit";
  const auto ref = reference(c);
  t0 = clock_type::now();
  const FieldFits fits = fit_fields(c, an_dir);
  stage("fit", true, seconds_since(t0));  // always made again (a fraction of a second)
  if (!stage_done(fit_dir, fit_hash)) {
    t0 = clock_type::now();
    fs::create_directories(fit_dir);
    write_file_atomic(fit_dir / "fit.json", fits_json(fits, c, ref).dump(2) + "\n");
    mark_done(fit_dir, "fit", fit_hash, seconds_since(t0));
  }
  const ModelFit& primary = fits.e.of(c.fit.model);
  say(name, "E profile, " + fit::brief_report(primary.fit));
  // A run that is not one steady state: its c and D are averages over what changed (docs/fit.md,
  // "Block errors").
  if (const auto w = drift_warning(primary); !w.empty())
    say(name, "warning: " + w + "; granwave analyse --discard-periods N analyses it after a transient");
  if (has_c_and_D(primary.fit)) out.primary = primary.fit, out.primary_blocks = primary.blocks;
  if (!has_c_and_D(primary.fit)) {
    say(name, "the primary fit gave no (c, D): the continuum stage is skipped");
    out.ok = false;
    out.loop = "skipped";
    run["continuum"] = {{"skipped", "the E profile's " + std::string(to_string(c.fit.model)) + " fit gave no c, D"}};
    finish_run(out);
    return out;
  }

  // 5. Continuum with the fitted c, D in the DEM's strip, analysed and fitted the same way.
  const auto co_dir = dir / "continuum";
  Case cc = c;
  cc.continuum.c = primary.fit.c;
  cc.continuum.D = primary.fit.D;
  cc.continuum.height = packing.gap() / c.system.width_d;
  const std::string chash = case_digest(cc);
  if (!stage_done(co_dir, chash)) {
    t0 = clock_type::now();
    say(name, "continuum solve with c = " + short_number(cc.continuum.c) + ", D = " + short_number(cc.continuum.D) +
                  ", height " + format_number(cc.continuum.height) + " L (" + std::string(to_string(cc.continuum.method)) +
                  " domain, top " + std::string(to_string(cc.continuum.top_boundary)) + ")");
    ProgressLine bar("continuum", "periods", static_cast<double>(cc.continuum.periods));
    const auto r = continuum::run_continuum_case(cc, co_dir, [&](double f) { return bar(f); },
                                                 g_one_rank_runs ? continuum::Communicator::self : continuum::Communicator::world);
    fit::analyse_fields(r.fields_file, co_dir / "analysis", 0, -1, [] { return !g_stop_requested; });
    run["continuum"] = {{"wall_seconds", r.solution.wall_seconds}, {"relative_l2_error_vs_exact", r.error_vs_exact},
                        {"c", cc.continuum.c}, {"D", cc.continuum.D}, {"height", cc.continuum.height}};
    stage("continuum", true, seconds_since(t0));
    save_run();
    mark_done(co_dir, "continuum", chash, seconds_since(t0));
  } else {
    stage("continuum", false, 0);
  }
  // The loop: the two-wave model is exact for a strip mode with any top boundary.
  {
    const auto d = fit_points(c, co_dir / "analysis" / "profile_E.csv", fit::Model::two_wave);
    const auto f = fit::fit_profile(d, fit::Model::two_wave);
    const double rc = std::abs(f.c / cc.continuum.c - 1), rD = std::abs(f.D / cc.continuum.D - 1);
    const bool ok = has_c_and_D(f) && rc <= 5e-3 && rD <= 5e-3;
    json loop{{"c_in", cc.continuum.c}, {"D_in", cc.continuum.D}, {"c_out", f.c}, {"D_out", f.D},
              {"relative_difference_c", rc}, {"relative_difference_D", rD}, {"tolerance", 5e-3},
              {"ok", ok}, {"fit", fit_json(f, d, ref)}};
    write_file_atomic(dir / "loop.json", loop.dump(2) + "\n");
    char off[64];
    std::snprintf(off, sizeof off, "%.1e and %.1e off", rc, rD);
    say(name, "continuum loop: fitted back c = " + short_number(f.c) + ", D = " + short_number(f.D) + " (" + off +
                  ") " + (ok ? "ok" : "NOT within 0.5 %"));
    if (!ok) out.ok = false;
    out.loop = ok ? "ok" : "off";
  }
  finish_run(out);
  return out;
}

// run_one with its log told how it ended when a stage throws (bad input found late, a
// failure, a stop), then the error passed on as before.
CaseOutcome run_logged(const fs::path& case_file, const Case& c, const fs::path& dir, const RunOptions& opt,
                       int threads) {
  try {
    return run_one(case_file, c, dir, opt, threads);
  } catch (const std::exception& e) {
    g_log.line(std::string("stopped: ") + e.what());
    g_log.close();
    throw;
  }
}

// The table granwave run ends with: each run's primary E fit, with its fit error (scaled by
// the misfit where that exceeds the block errors) and its jackknife over the run's blocks,
// chi2/dof, the continuum loop's check, and what each stage did.
void print_summary(const std::vector<CaseOutcome>& outcomes) {
  std::fprintf(stderr, "granwave run: summary (E profile, the case's fit.model; c [L omega_p], D [L^2 omega_p]; "
                       "errors: fit (scaled) [jackknife over the run's blocks])\n");
  std::fprintf(stderr, "  %-16s %-34s %-34s %9s %-7s %s\n", "run", "c", "D", "chi2/dof", "loop", "stages");
  // Padded by characters, not bytes: "±" is two bytes of UTF-8.
  auto pad = [](std::string t, std::size_t w) {
    std::size_t chars = 0;
    for (const unsigned char ch : t) chars += (ch & 0xC0) != 0x80;
    if (chars < w) t.append(w - chars, ' ');
    return t;
  };
  for (const auto& o : outcomes) {
    std::string c = "-", D = "-", chi = "-";
    if (o.primary) {
      const auto& f = *o.primary;
      auto jk = [&](double e) {
        char b[32];
        std::snprintf(b, sizeof b, " [%.2g]", e);
        return std::isfinite(e) && e > 0 ? std::string(b) : std::string();
      };
      c = with_error(f.c, f.c_err_scaled) + (o.primary_blocks ? jk(o.primary_blocks->c_err) : "");
      D = with_error(f.D, f.D_err_scaled) + (o.primary_blocks ? jk(o.primary_blocks->D_err) : "");
      char b[32];
      std::snprintf(b, sizeof b, "%.3g", f.summary.reduced_chi2);
      chi = b;
    }
    std::string st;
    for (const auto& [name, v] : o.stages.items()) {
      char b[64];
      if (v.value("ran", false))
        std::snprintf(b, sizeof b, "%s %.1f s", name.c_str(), v.value("wall_seconds", 0.0));
      else
        std::snprintf(b, sizeof b, "%s kept", name.c_str());
      st += (st.empty() ? "" : ", ") + std::string(b);
    }
    if (st.empty()) st = o.missing ? "not finished" : o.ok ? "(another process's)" : "failed";
    std::fprintf(stderr, "  %-16s %s %s %9s %-7s %s\n", o.dir.filename().c_str(), pad(c, 34).c_str(),
                 pad(D, 34).c_str(), chi.c_str(), o.loop.c_str(), st.c_str());
  }
}

// The report script: $GRANWAVE_REPORT_SCRIPT; else the copy installed beside this binary
// (<prefix>/share/granwave/report.py from <prefix>/bin/granwave, found from the binary's own
// path, so that a moved installation still finds its own); else, for the binary in the build
// tree that made it, the source tree's. An installed binary never runs the source tree's.
fs::path report_script() {
  if (const char* e = std::getenv("GRANWAVE_REPORT_SCRIPT"); e && *e) {
    if (!fs::exists(e)) throw RunError(std::string("GRANWAVE_REPORT_SCRIPT = ") + e + ": no such file");
    return e;
  }
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (ec) throw RunError("cannot read /proc/self/exe to find the report script; set GRANWAVE_REPORT_SCRIPT to its path");
  const fs::path beside = (exe.parent_path() / GRANWAVE_REPORT_SCRIPT_FROM_BINDIR).lexically_normal();
  if (fs::exists(beside)) return beside;
  if (fs::equivalent(exe.parent_path(), GRANWAVE_BUILD_DIR, ec) && fs::exists(GRANWAVE_SOURCE_REPORT_SCRIPT))
    return GRANWAVE_SOURCE_REPORT_SCRIPT;
  throw RunError("the report script was not found at " + beside.string() +
                 " (installed beside the binary by cmake --install); set GRANWAVE_REPORT_SCRIPT to its path");
}

int report_script_status(const fs::path& dir) {
  const fs::path script = report_script();
  if (!fs::exists("/usr/bin/python3")) throw RunError("/usr/bin/python3 is missing (apt-get install python3-matplotlib)");
  // Started with an argument vector, no shell: a path is one argument whatever it holds.
  const std::string python = "/usr/bin/python3", s = script.string(), d = dir.string();
  std::vector<char*> argv{const_cast<char*>(python.c_str()), const_cast<char*>(s.c_str()),
                          const_cast<char*>(d.c_str()), nullptr};
  pid_t pid = 0;
  if (const int e = posix_spawn(&pid, python.c_str(), nullptr, nullptr, argv.data(), environ); e != 0)
    throw RunError("could not start " + python + ": " + std::strerror(e));
  int st = 0;
  while (waitpid(pid, &st, 0) < 0)
    if (errno != EINTR) throw RunError(std::string("waiting for the report script: ") + std::strerror(errno));
  if (WIFSIGNALED(st)) return 128 + WTERMSIG(st);
  return WIFEXITED(st) ? WEXITSTATUS(st) : 1;
}

}  // namespace

void make_report(const fs::path& dir) {
  if (!fs::exists(dir / "run.json") && !fs::exists(dir / "study.json"))
    throw InputError({{dir.string(), "", "", "is not a granwave run or study directory (no run.json or study.json)"}});
  const int st = report_script_status(dir);
  if (st == 2) throw InputError({{dir.string(), "", "", "the report script could not read this directory (see above)"}});
  if (st != 0) throw RunError("the report script failed (exit " + std::to_string(st) + ")");
  std::fprintf(stderr, "granwave report: wrote %s\n", (dir / "report.html").c_str());
}

// Whether the run of `c` in `dir` is finished (its DIR/stage.json, written last).
bool run_finished(const fs::path& dir, const Case& c) { return stage_done(dir, case_digest(c)); }

// A study's run finished before for the same case (its digest) has nothing to redo: it is kept
// as it is, its log and run.json the record of the run that made it, and the study says so.
bool kept_as_finished(const fs::path& dir, const Case& c, const std::string& name) {
  if (!run_finished(dir, c)) return false;
  say(name, "finished before (kept)");
  return true;
}

// A finished run's outcome from its files (another process may have made it): its E profile,
// whether it succeeded (run.json), and its primary fit, redone from its profiles as the run
// itself made it.
CaseOutcome outcome_from_files(const fs::path& dir, const Case& c) {
  CaseOutcome o;
  o.dir = dir;
  o.c = c;
  o.e_profile = dir / "analysis" / "profile_E.csv";
  o.ok = run_finished(dir, c) && read_json(dir / "run.json").value("ok", false);
  if (fs::exists(o.e_profile)) {
    const auto fits = fit_fields(c, dir / "analysis");
    const auto& f = fits.e.of(c.fit.model).fit;
    if (has_c_and_D(f)) o.primary = f, o.primary_blocks = fits.e.of(c.fit.model).blocks;
  }
  if (fs::exists(dir / "run.json")) {  // what the process that made it did
    const json r = read_json(dir / "run.json");
    if (r.contains("stages"))
      for (const char* st : {"packing", "dem", "analysis", "fit", "continuum"})
        if (r["stages"].contains(st)) o.stages[st] = r["stages"][st];
    o.loop = r.value("loop", std::string("-"));
  }
  return o;
}

// A study's runs, `opt.jobs` at a time, each a `granwave run` process of its own on its
// resolved case with the threads divided between them (separate processes: netCDF and HDF5
// are not thread-safe, and a process's memory goes with it). Each child writes its stderr to
// its folder's granwave.log. The outcomes are made here from each run's files, the fits
// redone from its profiles (a fraction of a second), as a serial run's are.
std::vector<CaseOutcome> run_parallel(const std::vector<fs::path>& files, const std::vector<Case>& cases,
                                      const fs::path& out, const RunOptions& opt, int threads) {
  const std::size_t n = files.size();
  const int per_job = std::max(1, threads / opt.jobs);
  const std::string self = fs::read_symlink("/proc/self/exe").string();
  const fs::path cache = opt.packing_cache.empty() ? default_cache() : opt.packing_cache;
  // Packings that fewer runs than jobs would prepare: each on one thread while the runs that
  // need it wait, and the other cores idle. They are made here first, one at a time on all
  // the threads (the letter's six cases share one packing: 152 s on two threads instead of
  // ~300 s on one). As many missing packings as jobs or more are left to the runs, which then
  // prepare them side by side.
  if (opt.packing.empty()) {
    std::map<std::string, std::size_t> missing;  // key -> its first run
    for (std::size_t i = 0; i < n; ++i) {
      const auto key = dem::packing_key(cases[i]);
      if (!run_finished(out / files[i].stem(), cases[i]) && !fs::exists(cache / (key + ".gwp")))
        missing.emplace(key, i);
    }
    if (!missing.empty() && missing.size() < static_cast<std::size_t>(opt.jobs))
      for (const auto& [key, i] : missing) {
        if (g_stop_requested) break;
        cached_packing(cases[i], cache, threads, opt.resume, files[i].stem().string());
      }
  }
  std::vector<int> status(n, -1);
  std::map<pid_t, std::size_t> running;
  std::size_t next = 0, done = 0;
  auto start = [&](std::size_t i) {
    const fs::path dir = out / files[i].stem();
    fs::create_directories(dir);
    write_resolved_case(cases[i], dir);
    std::vector<std::string> args{self, "run", (dir / "case.resolved.toml").string(), "--out", dir.string(),
                                  "--threads", std::to_string(per_job), "--packing-cache", cache.string(), "--no-report"};
    if (opt.resume) args.push_back("--resume");
    if (opt.drop_fields) args.push_back("--drop-fields");
    if (!opt.packing.empty()) args.insert(args.end(), {"--packing", opt.packing.string()});
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    const std::string log = (dir / "granwave.log").string();
    // A resumed run's log goes on after the interrupted one's.
    posix_spawn_file_actions_addopen(&fa, STDERR_FILENO, log.c_str(),
                                     O_WRONLY | O_CREAT | (opt.resume ? O_APPEND : O_TRUNC), 0644);
    pid_t pid = 0;
    const int e = posix_spawn(&pid, self.c_str(), &fa, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&fa);
    if (e != 0) throw RunError("cannot start " + self + " for " + dir.string() + ": " + std::strerror(e));
    running[pid] = i;
    say(files[i].stem().string(), "started (pid " + std::to_string(pid) + ", " + std::to_string(per_job) +
                                      " threads; its log: " + log + ")");
  };
  bool forwarded = false;
  auto start_or_keep = [&](std::size_t i) {
    if (opt.resume && kept_as_finished(out / files[i].stem(), cases[i], files[i].stem().string())) {
      status[i] = 0;
      ++done;
      return;
    }
    start(i);
  };
  while (done < n) {
    while (!g_stop_requested && running.size() < static_cast<std::size_t>(opt.jobs) && next < n) start_or_keep(next++);
    if (done == n) break;
    if (running.empty()) break;  // stopped before the rest started
    // A stop (SIGINT/SIGTERM to this process): each run is told, checkpoints and ends as it
    // would alone. (Polled: the handlers restart system calls, so a wait would not return.)
    if (g_stop_requested && !forwarded) {
      for (const auto& [p, _] : running) ::kill(p, SIGINT);
      forwarded = true;
    }
    int st = 0;
    const pid_t pid = waitpid(-1, &st, WNOHANG);
    if (pid == 0 || (pid < 0 && errno == EINTR)) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      continue;
    }
    if (pid < 0) throw RunError(std::string("waiting for the study's runs: ") + std::strerror(errno));
    const auto it = running.find(pid);
    if (it == running.end()) continue;
    const std::size_t i = it->second;
    running.erase(it);
    status[i] = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + (WIFSIGNALED(st) ? WTERMSIG(st) : 0);
    ++done;
    say(files[i].stem().string(), status[i] == 0 ? "finished" : "ended with exit " + std::to_string(status[i]) +
                                                                    " (" + (out / files[i].stem() / "granwave.log").string() + ")");
  }
  if (g_stop_requested) throw RunError("interrupted: the study's finished runs are kept; continue with --resume");
  std::vector<CaseOutcome> outcomes(n);
  for (std::size_t i = 0; i < n; ++i) {
    outcomes[i] = outcome_from_files(out / files[i].stem(), cases[i]);
    outcomes[i].ok = outcomes[i].ok && status[i] == 0;
  }
  return outcomes;
}

// What a dry run prints: each run, the packings it needs, and the driven runs' cost.
void print_plan(const std::vector<fs::path>& files, const std::vector<Case>& cases,
                const std::vector<std::string>& labels) {
  std::set<std::string> keys;
  double driven = 0, driven_lammps = 0;
  std::fprintf(stderr, "%-24s %-16s %12s  %s\n", "run", "packing key", "particle-steps", "case");
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const auto key = dem::packing_key(cases[i]);
    keys.insert(key);
    // The steps from the case's smallest possible disk (dem_settings without a packing): at
    // most the run's, which the packing's actual smallest disk sets.
    const auto s = dem::dem_settings(cases[i], dem::Packing{});
    const double ps = static_cast<double>(cases[i].system.particles) * static_cast<double>(cases[i].drive.periods) *
                      static_cast<double>(s.steps_per_period);
    driven += ps;
    if (cases[i].dem.engine == DemEngine::lammps) driven_lammps += ps;
    std::fprintf(stderr, "%-24s %-16s %12.3g  %s\n", files[i].stem().c_str(), key.c_str(), ps, labels[i].c_str());
  }
  // The rates measured here: the own engine's on two threads at fig3's scale, LAMMPS' through
  // granwave on one rank with the sampling (2D quick case and 3D quick3d: 1.5-2.5e6).
  const double own = driven - driven_lammps;
  std::fprintf(stderr, "%zu runs, %zu distinct packings to prepare or take from the cache; the driven runs %.3g particle-steps (",
               cases.size(), keys.size(), driven);
  if (own > 0)
    std::fprintf(stderr, "%.2g h at 5e7 particle-steps/s, this 2-core machine's two-thread rate at 40,000 disks, for "
                 "granwave's engine%s", own / 5e7 / 3600.0, driven_lammps > 0 ? "; " : "");
  if (driven_lammps > 0)
    std::fprintf(stderr, "%.2g h for the LAMMPS engine's %.3g at 2e6 particle-steps/s, its one-rank rate here, divided "
                 "by the ranks", driven_lammps / 2e6 / 3600.0, driven_lammps);
  std::fprintf(stderr, "), each preparation more (the letter's protocol: ~4.5e5 steps of the packing's particles)\n");
}

// A follower rank of one case under mpiexec: each driven DEM rank 0 orders, until let go.
int follow_rank0(const Case& c, const fs::path& dem_dir, int threads) {
  for (;;) {
    const auto order = RankFollowers::receive();
    if (order.kind != RankFollowers::dem) return 0;
    // (Its pressure and contacts, which rank 0 measures for a LAMMPS data file, are no input of
    // the DEM: not measured again here.)
    const dem::Packing packing = dem::read_any_packing(order.packing);
    dem::DemRunOptions dopt;
    dopt.threads = threads;
    dopt.resume = order.resume != 0;
    try {
      dem::run_dem(c, packing, dem_dir, dopt);
    } catch (const std::exception&) {
      // Stopped with rank 0 (a signal, a LAMMPS error it reports): rank 0 says why and lets go.
    }
  }
}

int run_cases(const std::vector<fs::path>& inputs, const RunOptions& opt) {
  std::vector<fs::path> files;
  std::vector<Case> study_cases;  // a study file's runs, made by read_study
  std::vector<std::string> labels;
  std::string study_name;
  std::optional<Study> study_file;
  std::vector<std::size_t> point_of;  // a study file's run -> its point
  if (inputs.size() == 1 && is_study_file(inputs[0])) {
    study_file = read_study(inputs[0]);
    const Study& st = *study_file;
    for (std::size_t p = 0; p < st.points.size(); ++p)
      for (std::size_t r = 0; r < st.points[p].replicas.size(); ++r) {
        const auto& pt = st.points[p];
        point_of.push_back(p);
        files.push_back(inputs[0].parent_path() / (pt.name + "_s" + std::to_string(pt.replicas[r].system.seed) + ".toml"));
        study_cases.push_back(pt.replicas[r]);
        labels.push_back(pt.replicas[r].source);
      }
    study_name = inputs[0].stem().string();
  } else
  for (const auto& in : inputs) {
    if (is_study_file(in))
      throw InputError({{in.string(), "[study]", "", "a study file is run alone (granwave run STUDY.toml)"}});
    if (fs::is_directory(in)) {
      std::vector<fs::path> found;
      for (const auto& e : fs::directory_iterator(in))
        if (e.path().extension() == ".toml" && e.is_regular_file()) found.push_back(e.path());
      std::sort(found.begin(), found.end());
      if (found.empty()) throw InputError({{in.string(), "", "", "holds no case files (*.toml)"}});
      files.insert(files.end(), found.begin(), found.end());
      study_name = fs::absolute(in).lexically_normal().filename().string();
      if (study_name.empty()) study_name = fs::absolute(in).lexically_normal().parent_path().filename().string();
    } else {
      if (!fs::exists(in)) throw InputError({{in.string(), "", "", "no such case file"}});
      files.push_back(in);
    }
  }
  // Read every case first: bad input stops the run before any work.
  std::vector<Case> cases = study_cases;
  if (study_cases.empty()) {
    std::vector<Problem> problems;
    for (const auto& f : files) {
      try {
        cases.emplace_back(read_case(f));
      } catch (const InputError& e) {
        problems.insert(problems.end(), e.problems().begin(), e.problems().end());
      }
    }
    if (!problems.empty()) throw InputError(problems);
  }
  if (opt.engine)
    for (auto& c : cases) c.dem.engine = *opt.engine;
  // --jobs 0 (the default): a study runs as many runs at once as there are threads, one thread
  // each, as memory allows (bench/results/jobs-default-20261225/: two one-thread runs beat one
  // two-thread run by 8-17 % here); one case, a shard or an MPI rank runs one at a time.
  int jobs = opt.jobs;
  if (jobs == 0) {
    jobs = 1;
    const bool many = files.size() > 1 && opt.shard_count == 0 && !opt.gather && !opt.dry_run;
    if (many && continuum::PetscSession::size() <= 1) {
      const int threads_all = opt.threads > 0 ? opt.threads : std::max(1, omp_get_num_procs());
      jobs = static_cast<int>(std::min<std::size_t>(static_cast<std::size_t>(threads_all), files.size()));
      const double limit = memory_limit();
      double need = 0;
      for (const auto& c : cases) need = std::max(need, memory_need(c, Stages::all).bytes);
      while (jobs > 1 && limit > 0 && need * jobs > limit) --jobs;
    }
  }
  for (std::size_t i = 0; i < files.size(); ++i)
    check_memory(cases[i], Stages::all, cases[i].source, static_cast<int>(std::min<std::size_t>(jobs, files.size())));
  if (labels.empty())
    for (const auto& f : files) labels.push_back(f.string());
  if (opt.dry_run) {
    print_plan(files, cases, labels);
    return 0;
  }
  const bool study = files.size() > 1 || study_file.has_value();
  if (study_name.empty()) study_name = study ? "study" : files[0].stem().string();
  const fs::path out = opt.out.empty() ? fs::path("out") / study_name : opt.out;
  const int threads = opt.threads > 0 ? opt.threads : std::max(1, omp_get_num_procs());
  install_stop_handlers();
  // Under mpiexec (or srun) with R ranks, a study is spread over them: rank r takes the runs a
  // --shard r/R would, each run on its one rank; the last rank to finish makes study.json.
  RunOptions ropt = opt;
  ropt.jobs = jobs;
  const int ranks = opt.gather ? 1 : continuum::PetscSession::size();  // (granwave report starts no MPI)
  if (ranks > 1 && !study) {
    // One case on several ranks: its driven DEM through LAMMPS on all of them, the rest on rank 0.
    if (cases[0].dem.engine != DemEngine::lammps)
      throw InputError({{"command line", "mpiexec -n " + std::to_string(ranks), "",
                         "one case runs on several MPI ranks only through the LAMMPS engine (dem.engine = \"lammps\" "
                         "or --engine lammps); granwave's own engine runs on one rank (give several cases, a folder or "
                         "a study file to spread runs over ranks)"}});
    if (opt.shard_count > 0 || opt.jobs > 1)
      throw InputError({{"command line", "--shard/--jobs", "", "take a study; one case under mpiexec gives neither"}});
    g_one_rank_runs = true;  // the continuum solve: rank 0's alone
    if (continuum::PetscSession::rank() != 0) return follow_rank0(cases[0], out / "dem", threads);
    static RankFollowers followers;
    g_followers = &followers;
  }
  // Rank 0 lets its followers go however it ends (a throw too); their exit code is 0, rank 0's
  // is the run's, and mpiexec returns the worst.
  struct ReleaseFollowers {
    ~ReleaseFollowers() {
      if (g_followers) g_followers->release();
    }
  } release_followers;
  if (ranks > 1 && !opt.gather && study) {
    if (opt.shard_count > 0 || ropt.jobs > 1)
      throw InputError({{"command line", "--shard/--jobs", "", "under mpiexec the ranks are the shards: give neither"}});
    ropt.shard_index = continuum::PetscSession::rank();
    ropt.shard_count = ranks;
    g_one_rank_runs = true;
    std::fprintf(stderr, "granwave run: rank %d of %d: runs %d, %d + %d, ... of %zu\n", ropt.shard_index, ranks,
                 ropt.shard_index, ropt.shard_index, ranks, files.size());
  }
  const bool sharded = ropt.shard_count > 0;
  if (sharded && !study) throw InputError({{"command line", "--shard", "", "takes a study: several cases, a folder or a study file"}});
  if (sharded && ropt.jobs > 1) throw InputError({{"command line", "--shard/--jobs", "", "give one or the other"}});
  // One run per folder (a study's: all its cases'); shards share the study's folder and lock
  // each run's instead.
  std::optional<FileLock> lock;
  if (!sharded && !opt.gather) lock = lock_output_folder(out);
  // What `granwave report OUT` needs to gather the study while runs are missing: its inputs.
  if (study && !opt.gather) {
    json plan{{"inputs", json::array()}, {"runs", json::array()}, {"version", version_string()}};
    for (const auto& in : inputs) plan["inputs"].push_back(fs::absolute(in).lexically_normal().string());
    for (const auto& f : files) plan["runs"].push_back(f.stem().string());
    fs::create_directories(out);
    write_file_atomic(out / "study-plan.json", plan.dump(2) + "\n");
  }

  std::vector<CaseOutcome> outcomes;
  bool ok = true;
  std::vector<std::string> missing_runs;  // gathering: runs not finished yet
  if (opt.gather) {
    for (std::size_t i = 0; i < files.size(); ++i) {
      const fs::path dir = out / files[i].stem();
      if (run_finished(dir, cases[i])) {
        outcomes.push_back(outcome_from_files(dir, cases[i]));
      } else {
        missing_runs.push_back(files[i].stem().string());
        CaseOutcome m;
        m.dir = dir, m.c = cases[i], m.ok = false, m.missing = true;
        outcomes.push_back(m);
      }
    }
    for (const auto& o : outcomes) ok = ok && o.ok;
  } else if (sharded) {
    for (std::size_t i = 0; i < files.size(); ++i) {
      if (static_cast<int>(i % static_cast<std::size_t>(ropt.shard_count)) != ropt.shard_index) continue;
      const fs::path dir = out / files[i].stem();
      if (kept_as_finished(dir, cases[i], files[i].stem().string())) continue;
      const FileLock run_lock = lock_output_folder(dir);
      try {  // as a serial study, a shard goes on past a run that fails (it stays unfinished)
        ok = run_logged(files[i], cases[i], dir, opt, threads).ok && ok;
      } catch (const RunError& e) {
        if (g_stop_requested) throw;
        say(files[i].stem().string(), std::string("failed: ") + e.what() + "; the shard goes on without it");
        ok = false;
      }
    }
    // The last shard to finish makes study.json from every run's files.
    std::vector<std::string> missing;
    for (std::size_t i = 0; i < files.size(); ++i)
      if (!run_finished(out / files[i].stem(), cases[i])) missing.push_back(files[i].stem().string());
    if (!missing.empty()) {
      std::string list;
      for (const auto& m : missing) list += (list.empty() ? "" : ", ") + m;
      std::fprintf(stderr, "granwave run: shard %d/%d done; %zu runs of the study are not finished (%s): the last "
                   "shard to finish makes study.json\n", ropt.shard_index, ropt.shard_count, missing.size(), list.c_str());
      return ok ? 0 : 1;
    }
    try {
      lock = FileLock::try_exclusive(out / ".study.lock", out.string());
    } catch (const InputError&) {
      std::fprintf(stderr, "granwave run: shard %d/%d done; another shard is writing study.json\n", ropt.shard_index,
                   ropt.shard_count);
      return ok ? 0 : 1;
    }
    for (std::size_t i = 0; i < files.size(); ++i) outcomes.push_back(outcome_from_files(out / files[i].stem(), cases[i]));
    for (const auto& o : outcomes) ok = ok && o.ok;
  } else if (study && ropt.jobs > 1) {
    std::fprintf(stderr, "granwave run: %d runs at once, %d thread%s each (--jobs)\n", ropt.jobs,
                 std::max(1, threads / ropt.jobs), threads / ropt.jobs > 1 ? "s" : "");
    outcomes = run_parallel(files, cases, out, ropt, threads);
    for (const auto& o : outcomes) ok = ok && o.ok;
  } else {
    for (std::size_t i = 0; i < files.size(); ++i) {
      const fs::path dir = study ? out / files[i].stem() : out;
      if (!study) {
        outcomes.push_back(run_logged(files[i], cases[i], dir, opt, threads));
      } else {
        // A study goes on past a run that fails (a packing that does not relax near jamming,
        // say): it is named, kept out of the fits, and the study exits 1. A stop still ends it.
        try {
          if (opt.resume && kept_as_finished(dir, cases[i], files[i].stem().string())) {
            outcomes.push_back(outcome_from_files(dir, cases[i]));
          } else {
            outcomes.push_back(run_logged(files[i], cases[i], dir, opt, threads));
          }
        } catch (const RunError& e) {
          if (g_stop_requested) throw;
          say(files[i].stem().string(), std::string("failed: ") + e.what() + "; the study goes on without it");
          CaseOutcome failed;
          failed.dir = dir, failed.c = cases[i], failed.ok = false;
          outcomes.push_back(failed);
        }
      }
      ok = ok && outcomes.back().ok;
      if (opt.report && !study) make_report(dir);
    }
  }
  if (study) {
    // One joint (c, D) over the cases' E profiles, each with its own amplitudes.
    json st{{"cases", json::array()}, {"version", version_string()}};
    if (opt.gather) {
      st["complete"] = missing_runs.empty();
      st["missing"] = missing_runs;
    }
    std::vector<fit::ProfileData> data;
    std::vector<std::string> profiles;
    const auto model = outcomes[0].c.fit.model;
    // Runs without an E profile (failed before their analysis) are named but not fitted.
    std::vector<std::size_t> data_of(outcomes.size(), SIZE_MAX);
    for (std::size_t i = 0; i < outcomes.size(); ++i) {
      const auto& o = outcomes[i];
      st["cases"].push_back({{"name", o.dir.filename().string()}, {"dir", o.dir.string()}, {"ok", o.ok}});
      if (o.e_profile.empty() || !fs::exists(o.e_profile)) continue;
      data_of[i] = data.size();
      data.push_back(fit_points(o.c, o.e_profile, model));
      profiles.push_back(o.e_profile.string());
    }
    if (data.empty()) throw RunError("no run of the study gave an E profile: nothing to fit");
    const auto jf = fit::fit_joint(data, model, false);
    st["joint"] = {{"model", std::string(fit::to_string(model))}, {"status", to_string(jf.summary.status)},
                   {"summary", fit::brief_report(jf)},
                   {"message", jf.summary.message}, {"c", jf.c}, {"D", jf.D}, {"c_err", jf.c_err},
                   {"D_err", jf.D_err}, {"reduced_chi2", jf.summary.reduced_chi2},
                   {"misfit_scale", jf.misfit_scale}, {"c_err_scaled", jf.c_err_scaled}, {"D_err_scaled", jf.D_err_scaled}};
    if (jf.summary.converged()) {
      if (const auto je = joint_block_errors_of(profiles, data, model, false))
        st["joint"]["block_errors"] = joint_block_errors_json(*je, false, "D");
    }
    for (std::size_t i = 0; i < outcomes.size(); ++i)
      if (data_of[i] != SIZE_MAX && data_of[i] < jf.q.size())
        st["cases"][i]["q_joint"] = {{"re", jf.q[data_of[i]].real()}, {"im", jf.q[data_of[i]].imag()}};
    if (study_file) {
      std::vector<ReplicaResult> rr;
      for (std::size_t i = 0; i < outcomes.size(); ++i)
        rr.push_back({point_of[i], outcomes[i].dir, outcomes[i].e_profile, &outcomes[i].c, outcomes[i].primary,
                      data_of[i] == SIZE_MAX ? nullptr : &data[data_of[i]]});
      const json results = study_results_json(*study_file, rr, out);
      for (const char* key : {"points", "sweep", "dispersion_map"})
        if (results.contains(key)) st[key] = results.at(key);
    }
    // The letter suggests a frequency-dependent D: the same joint fit with D = D0 omega^beta
    // (informative only when the study spans frequencies).
    const auto jp = fit::fit_joint(data, model, true);
    st["joint_d_power"] = {{"model", std::string(fit::to_string(model))}, {"D_model", "D(omega) = D0 omega^beta"},
                           {"status", to_string(jp.summary.status)}, {"summary", fit::brief_report(jp)}, {"message", jp.summary.message}, {"c", jp.c},
                           {"D0", jp.D}, {"beta", jp.beta}, {"c_err", jp.c_err}, {"D0_err", jp.D_err},
                           {"beta_err", jp.beta_err}, {"reduced_chi2", jp.summary.reduced_chi2},
                           {"misfit_scale", jp.misfit_scale}, {"c_err_scaled", jp.c_err_scaled},
                           {"D0_err_scaled", jp.D_err_scaled}, {"beta_err_scaled", jp.beta_err_scaled}};
    if (jp.summary.converged()) {
      if (const auto je = joint_block_errors_of(profiles, data, model, true))
        st["joint_d_power"]["block_errors"] = joint_block_errors_json(*je, true, "D0");
    }
    fs::create_directories(out);
    write_file_atomic(out / "study.json", st.dump(2) + "\n");
    std::fprintf(stderr, "granwave %s: %s\n", opt.gather ? "report" : "run", fit::brief_report(jf).c_str());
    if (!jf.summary.converged()) ok = false;
    if (!missing_runs.empty()) {
      std::string list;
      for (const auto& m : missing_runs) list += (list.empty() ? "" : ", ") + m;
      std::fprintf(stderr, "granwave report: %zu of %zu runs not finished (%s): study.json holds the others\n",
                   missing_runs.size(), files.size(), list.c_str());
    }
    if (opt.report) make_report(out);
  }
  if (!opt.dry_run) print_summary(outcomes);
  return ok ? 0 : 1;
}

int report_dir(const fs::path& dir) {
  const fs::path plan_file = dir / "study-plan.json";
  if (!fs::exists(plan_file)) {
    make_report(dir);
    return 0;
  }
  const json plan = read_json(plan_file);
  std::vector<fs::path> inputs;
  for (const auto& in : plan.at("inputs")) inputs.emplace_back(in.get<std::string>());
  RunOptions opt;
  opt.out = dir;
  opt.gather = true;
  // A study being gathered while its runs go on: the runs' own folders are locked by their
  // writers, and study.json is written whole (atomically), so reading here is safe.
  return run_cases(inputs, opt);
}

}  // namespace granwave::app
