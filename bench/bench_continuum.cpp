// Continuum solver benchmarks on the letter's reference case (c = 0.025, D = 0.01, lambda = L,
// omega = 1, 40,000-disk strip) at the default grid: the time-domain run from rest to its
// periodic state (default periods) with each fixed-step integrator (the default IMEX at 12
// steps per period and the ERK at its stability limit, 224), and the frequency-domain solve.
// One core (one rank).
#include <benchmark/benchmark.h>

#include "granwave/continuum/solver.hpp"
#include "granwave/core/case.hpp"

using namespace granwave;
using namespace granwave::continuum;

namespace {
StripProblem reference(TopBoundary top) {
  const Case c;
  StripProblem p;
  p.c = 0.025;
  p.D = 0.01;
  p.omega = 1.0;
  p.k = 6.283185307179586;
  p.height = derive(c).height_L;
  p.top = top;
  p.nx = c.continuum.nx;
  p.nz = c.continuum.nz;
  return p;
}

// Args: the top condition (0 Dirichlet, 2 absorbing), the integrator (0 imex, 1 fixed ERK).
void BM_TimeDomainPeriodicState(benchmark::State& state) {
  const auto p = reference(static_cast<TopBoundary>(state.range(0)));
  TimeOptions opt;  // the case-file defaults
  opt.integrator = state.range(1) == 0 ? Integrator::imex : Integrator::fixed;
  state.SetLabel(std::string(to_string(opt.integrator)));
  Solution s;
  for (auto _ : state) s = solve_time_domain(p, opt, Communicator::self);
  state.counters["rel_l2_error"] = relative_l2_error(s.z, s.p, p);
  state.counters["steps"] = static_cast<double>(s.steps);
  state.counters["rhs_evals"] = static_cast<double>(s.rhs_evaluations);
  state.counters["node_steps_per_s"] = benchmark::Counter(
      static_cast<double>(s.steps) * static_cast<double>((p.nz + 1) * p.nx),
      benchmark::Counter::kIsIterationInvariantRate);
}

void BM_FrequencyDomainSolve(benchmark::State& state) {
  const auto p = reference(static_cast<TopBoundary>(state.range(0)));
  Solution s;
  for (auto _ : state) s = solve_frequency_domain(p, Communicator::self);
  state.counters["rel_l2_error"] = relative_l2_error(s.z, s.p, p);
}
}  // namespace

BENCHMARK(BM_TimeDomainPeriodicState)
    ->Args({0, 0})
    ->Args({0, 1})
    ->Unit(benchmark::kSecond)
    ->Iterations(1)
    ->UseRealTime();
BENCHMARK(BM_FrequencyDomainSolve)->Arg(0)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

int main(int argc, char** argv) {
  char arg0[] = "bench_continuum";
  char* args[] = {arg0, nullptr};
  PetscSession petsc(1, args);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
