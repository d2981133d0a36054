// The DEM's driven step with field sampling on, on the shared LAMMPS packings (10,000 and
// 40,000 disks; ../shared/anchors/lammps/data), 1 and 2 threads: particle-steps per second of
// the engine and the sampler as a run uses them (the drive and law of bench/lammps_N*.toml:
// textbook damping, A = 0.6 d, lambda = L, omega = 0.3 * 2 pi / tau, a sample every 4 steps,
// the driven run's default skin).
// The side-by-side comparison with LAMMPS is bench/dem_vs_lammps.sh (whole runs, one script).
#include <benchmark/benchmark.h>

#include <cmath>
#include <filesystem>
#include <map>

#include "granwave/dem/measure.hpp"
#include "granwave/dem/packing_io.hpp"
#include "granwave/dem/run.hpp"

using namespace granwave;
namespace fs = std::filesystem;

namespace {

const dem::Packing& packing(int n) {
  static std::map<int, dem::Packing> cache;
  auto it = cache.find(n);
  if (it == cache.end()) {
    const fs::path dir = fs::path(GRANWAVE_SOURCE_DIR) / ".." / "shared" / "anchors" / "lammps" / "data";
    it = cache.emplace(n, dem::read_lammps_data(dir / ("packed_N" + std::to_string(n) + ".data"))).first;
  }
  return it->second;
}

void BM_DrivenStep(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0)), threads = static_cast<int>(state.range(1));
  const fs::path data = fs::path(GRANWAVE_SOURCE_DIR) / ".." / "shared" / "anchors" / "lammps" / "data";
  if (!fs::exists(data / ("packed_N" + std::to_string(n) + ".data"))) {
    state.SkipWithError("the shared LAMMPS packings (../shared/anchors/lammps/data) are not here");
    return;
  }
  const auto& p = packing(n);
  const auto prm = dem::engine_params(4000, 0.9, 0.1, 0.5, 0.1, 0.9, 0.5, dem::DampingMode::textbook,
                                      7.028764201247983e-4, DemOptions{}.skin_d, 0.2);  // a run's default skin
  dem::Engine e(p, prm, threads);
  dem::WallMotion m;
  m.amplitude = 0.6;
  m.omega = 0.3 * 2 * M_PI;
  m.k = 2 * M_PI / p.width;
  e.set_wall_motion(m);
  dem::FieldSampler s(64, 64, p.width, p.z_bot + 0.5, p.z_top - 0.5);
  const std::int64_t steps = 400;
  for (auto _ : state) {
    for (std::int64_t k = 1; k <= steps; ++k) {
      // As granwave dem runs it: the state and contact sums where the sampler reads them.
      e.step(k % 4 == 0 ? dem::Engine::Output::sample : dem::Engine::Output::dynamics);
      if (k % 4 == 0) s.sample(e);
    }
  }
  state.counters["particle_steps_per_s"] = benchmark::Counter(
      static_cast<double>(e.mobile_count()) * static_cast<double>(steps) * static_cast<double>(state.iterations()),
      benchmark::Counter::kIsRate);
  state.counters["rebuilds"] = static_cast<double>(e.profile().rebuilds);
}

}  // namespace

BENCHMARK(BM_DrivenStep)->Args({10000, 1})->Args({10000, 2})->Args({40000, 1})->Args({40000, 2})
    ->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);
BENCHMARK_MAIN();
