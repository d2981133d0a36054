// analyse + fit of a 64 x 64 x (16 x 200) field (the DEM's default sampling over 200 periods),
// one core: the target is under 1 s.
#include <benchmark/benchmark.h>

#include <cmath>
#include <filesystem>
#include <random>

#include "granwave/continuum/exact.hpp"
#include "granwave/core/fields.hpp"
#include "granwave/fit/analyse.hpp"
#include "granwave/fit/profile_fit.hpp"

using namespace granwave;
namespace fs = std::filesystem;

namespace {
fs::path make_fields() {
  const std::size_t nx = 64, nz = 64, W = 16, periods = 200;
  const double k = 6.283185307179586, window = k / static_cast<double>(W);
  const auto dir = fs::temp_directory_path() / "granwave_bench_fit";
  fs::create_directories(dir);
  FieldsLayout lay;
  for (std::size_t i = 0; i < nx; ++i) lay.x.push_back((static_cast<double>(i) + 0.5) / static_cast<double>(nx));
  for (std::size_t j = 0; j < nz; ++j) lay.z.push_back(0.559 * (static_cast<double>(j) + 0.5) / static_cast<double>(nz));
  lay.fields.push_back({"E", "synthetic elastic energy", "1"});
  lay.attributes = {{"omega", 1.0}, {"k", k}, {"mode", std::int64_t{1}}, {"windows_per_period", std::int64_t{16}},
                    {"window_length", window}, {"discard_periods", std::int64_t{10}}, {"blocks", std::int64_t{8}},
                    {"origin", std::string("synthetic")}, {"width_d", 250.0}};
  const auto m = continuum::exact_strip_mode(1.0, k, 0.025, 0.01, 0.559, TopBoundary::dirichlet, {0, -1});
  std::mt19937_64 rng(1);
  std::normal_distribution<double> noise(0.0, 0.3);
  FieldsWriter out(dir / "fields.nc", lay);
  std::vector<double> f(nz * nx);
  for (std::size_t w = 0; w < W * periods; ++w) {
    const double t = (static_cast<double>(w) + 0.5) * window;
    for (std::size_t j = 0; j < nz; ++j) {
      const double e = (m(lay.z[j]) * std::polar(1.0, t)).real();
      for (std::size_t i = 0; i < nx; ++i) f[j * nx + i] = 5.0 + std::sin(k * lay.x[i]) * e + noise(rng);
    }
    out.append(t - window / 2, t + window / 2, {f.data()});
  }
  out.close();
  return dir;
}

void BM_AnalyseAndFit(benchmark::State& state) {
  static const auto dir = make_fields();
  double c = 0;
  for (auto _ : state) {
    const auto a = fit::analyse_fields(dir / "fields.nc", dir / "out");
    const auto d = fit::select_points(a.fields[0].profile, "bench", 0.02, 0.539, fit::Model::two_wave);
    c = fit::fit_profile(d, fit::Model::two_wave).c;
  }
  state.counters["c"] = c;
}
}  // namespace

BENCHMARK(BM_AnalyseAndFit)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_MAIN();
