#include "granwave/continuum/run.hpp"

#include <mpi.h>

#include <cmath>
#include <memory>
#include <nlohmann/json.hpp>

#include "granwave/core/atomic_file.hpp"
#include "granwave/core/errors.hpp"
#include "granwave/core/fields.hpp"
#include "granwave/core/memory.hpp"
#include "granwave/core/profile.hpp"
#include "granwave/core/version.hpp"
#include "granwave/continuum/exact.hpp"
#include "petsc_util.hpp"

namespace granwave::continuum {

StripProblem problem_from_case(const Case& c) {
  const auto d = derive(c);
  StripProblem p;
  p.c = c.continuum.c;
  p.D = c.continuum.D;
  p.omega = d.omega;
  p.k = d.k;
  p.height = d.height_L;
  p.amplitude = c.continuum.amplitude;
  p.top = c.continuum.top_boundary;
  p.nx = c.continuum.nx;
  p.nz = c.continuum.nz;
  return p;
}

TimeOptions time_options_from_case(const Case& c) {
  TimeOptions t;
  t.periods = c.continuum.periods;
  t.discard_periods = c.continuum.discard_periods;
  t.windows_per_period = c.sampling.windows_per_period;
  t.blocks = c.sampling.blocks;
  t.integrator = c.continuum.integrator;
  t.steps_per_period = c.continuum.steps_per_period;
  t.cfl = c.continuum.cfl;
  t.samples_per_window = c.continuum.samples_per_window;
  t.rtol = c.continuum.rtol;
  t.atol = c.continuum.atol;
  return t;
}

namespace {

// Output rows and columns: every stride-th node, so fields.nc stays near the sampling grid.
struct Subsample {
  std::size_t sx, sz, nx, nz;
  std::vector<double> x, z;
  std::vector<double> frame;
  Subsample(const Solution& s, const Case& c) {
    sx = std::max<std::size_t>(1, s.x.size() / static_cast<std::size_t>(c.sampling.nx));
    sz = std::max<std::size_t>(1, (s.z.size() - 1) / static_cast<std::size_t>(c.sampling.nz));
    for (std::size_t i = 0; i < s.x.size(); i += sx) x.push_back(s.x[i]);
    for (std::size_t j = 0; j < s.z.size(); j += sz) z.push_back(s.z[j]);
    nx = x.size();
    nz = z.size();
    frame.resize(nx * nz);
  }
  const double* take(const std::vector<double>& full, std::size_t full_nx) {
    for (std::size_t j = 0; j < nz; ++j)
      for (std::size_t i = 0; i < nx; ++i) frame[j * nx + i] = full[j * sz * full_nx + i * sx];
    return frame.data();
  }
};

FieldsLayout layout_for(const Case& c, const StripProblem& p, const Subsample& sub,
                        std::int64_t periods, std::int64_t discard) {
  const auto d = derive(c);
  FieldsLayout l;
  l.x = sub.x;
  l.z = sub.z;
  l.fields.push_back({"E", "continuum field E of the damped wave equation (window mean)", "1"});
  const double period = 2.0 * M_PI / p.omega;
  l.attributes = {{"title", std::string("granwave continuum solution")},
                  {"origin", std::string("continuum")},
                  {"method", std::string(to_string(c.continuum.method))},
                  {"granwave_version", version_string()},
                  {"omega", p.omega},
                  {"k", p.k},
                  {"mode", d.mode},
                  {"c", p.c},
                  {"D", p.D},
                  {"height", p.height},
                  {"amplitude", p.amplitude},
                  {"top_boundary", std::string(to_string(p.top))},
                  {"windows_per_period", c.sampling.windows_per_period},
                  {"window_length", period / static_cast<double>(c.sampling.windows_per_period)},
                  {"periods", periods},
                  {"discard_periods", discard},
                  {"blocks", c.sampling.blocks},
                  {"width_d", c.system.width_d},
                  {"case", to_toml(c)}};
  return l;
}

Profile make_profile(const Case& c, const StripProblem& p, const Solution& s) {
  Profile prof;
  prof.set("field", "E");
  prof.set("source", "continuum");
  prof.set("omega", p.omega);
  prof.set("k", p.k);
  prof.set("c", p.c);
  prof.set("D", p.D);
  prof.set("height", p.height);
  prof.set("top_boundary", std::string(to_string(p.top)));
  prof.set("amplitude", p.amplitude);
  prof.set("method", std::string(to_string(c.continuum.method)));
  prof.set("grid", std::to_string(p.nx) + "x" + std::to_string(p.nz));
  prof.set("normalisation", "E = sin(kx) Re[P(z) exp(i omega t)]; drive P(0) = -i amplitude");
  prof.set("version", version_string());
  prof.z = s.z;
  prof.p = s.p;
  return prof;
}

}  // namespace

RunResult run_continuum_case(const Case& c, const std::filesystem::path& out, const Progress& progress,
                             Communicator comm) {
  RunResult r;
  r.problem = problem_from_case(c);
  const int rank = comm == Communicator::self ? 0 : PetscSession::rank();
  r.fields_file = out / "fields.nc";
  r.profile_file = out / "profile_E.csv";
  r.summary_file = out / "continuum.json";
  if (rank == 0) {
    std::filesystem::create_directories(out);
    write_resolved_case(c, out);
  }
  const double period = 2.0 * M_PI / r.problem.omega;
  const auto W = c.sampling.windows_per_period;
  const double window = period / static_cast<double>(W);

  if (c.continuum.method == ContinuumMethod::time) {
    const auto opt = time_options_from_case(c);
    std::unique_ptr<FieldsWriter> writer;
    std::unique_ptr<Subsample> sub;
    FrameSink sink = [&](std::int64_t, double t0, double t1, const std::vector<double>& frame) {
      if (!writer) {
        Solution geometry;
        strip_nodes(r.problem, geometry.x, geometry.z);
        sub = std::make_unique<Subsample>(geometry, c);
        writer = std::make_unique<FieldsWriter>(
            r.fields_file, layout_for(c, r.problem, *sub, opt.periods, opt.discard_periods));
      }
      writer->append(t0, t1, {sub->take(frame, static_cast<std::size_t>(r.problem.nx))});
    };
    r.solution = solve_time_domain(r.problem, opt, comm, sink, progress);
    release_free_memory();  // the integrator's and the grid's (the next stage runs beside nothing)
    if (rank == 0 && writer) writer->close();
  } else {
    r.solution = solve_frequency_domain(r.problem, comm);
    release_free_memory();  // the LU's: ~600 MB at 256 x 960 (bench/results/letter-study-20261217/)
    // A stop asked for during the solve (one factorisation, not interruptible) takes effect
    // here, before anything is written.
    if (progress && !progress(0.5)) throw RunError("interrupted after the frequency-domain solve; nothing written");
    if (rank == 0) {
      // Window means of Re[P(x,z) e^{i omega t}] over the kept periods, exactly.
      const std::int64_t periods = c.continuum.periods - c.continuum.discard_periods;
      Subsample sub(r.solution, c);
      FieldsWriter writer(r.fields_file, layout_for(c, r.problem, sub, periods, 0));
      const double sinc = std::sin(0.5 * r.problem.omega * window) / (0.5 * r.problem.omega * window);
      const std::size_t nxn = r.solution.x.size();
      std::vector<double> frame(r.solution.z.size() * nxn);
      for (std::int64_t w = 0; w < periods * W; ++w) {
        const double t0 = static_cast<double>(w) * window, tc = t0 + 0.5 * window;
        const double cr = std::cos(r.problem.omega * tc), ci = std::sin(r.problem.omega * tc);
        for (std::size_t n = 0; n < frame.size(); ++n)
          frame[n] = sinc * (r.solution.field_re[n] * cr - r.solution.field_im[n] * ci);
        writer.append(t0, t0 + window, {sub.take(frame, nxn)});
        if (progress && !progress(0.5 + 0.5 * static_cast<double>(w + 1) / static_cast<double>(periods * W)))
          throw RunError("interrupted while writing " + r.fields_file.string() + "; nothing written");
      }
      writer.close();
    }
  }
  if (rank == 0) {
    r.error_vs_exact = relative_l2_error(r.solution.z, r.solution.p, r.problem);
    write_profile_csv(r.profile_file, make_profile(c, r.problem, r.solution));
    nlohmann::json j;
    j["method"] = to_string(c.continuum.method);
    j["solver"] = r.solution.solver;
    j["grid"] = {{"nx", r.problem.nx}, {"nz", r.problem.nz}};
    j["c"] = r.problem.c;
    j["D"] = r.problem.D;
    j["omega"] = r.problem.omega;
    j["k"] = r.problem.k;
    j["height"] = r.problem.height;
    j["top_boundary"] = to_string(r.problem.top);
    j["steps"] = r.solution.steps;
    j["rhs_evaluations"] = r.solution.rhs_evaluations;
    j["dt"] = r.solution.dt;
    j["ksp_iterations"] = r.solution.ksp_iterations;
    j["wall_seconds"] = r.solution.wall_seconds;
    j["relative_l2_error_vs_exact"] = r.error_vs_exact;
    j["ranks"] = comm == Communicator::self ? 1 : PetscSession::size();
    j["version"] = version_string();
    write_file_atomic(r.summary_file, j.dump(2) + "\n");
  }
  return r;
}

}  // namespace granwave::continuum
