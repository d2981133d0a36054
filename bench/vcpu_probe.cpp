// What each CPU of this machine does alone, and while the other is busy too: the reading that
// tells a side-by-side run's two-thread figures from the machine's state at that moment. On a
// shared VM the vCPUs need not be alike: a vCPU whose physical core or cache is busy with
// another tenant's work runs cache-bound code slower while plain arithmetic runs as fast
// (bench/NOTES.md, "What the two vCPUs are"). Four loops, each timed for --seconds:
//   fma    ten independent 4-wide multiply-add chains in registers (arithmetic throughput)
//   l2     independent random loads from 256 KiB (the second-level cache)
//   l3     independent random loads from 8 MiB (the shared last-level cache; the DEM's
//          40,000-disk step touches ~35 MB)
//   dram   independent random loads from 256 MiB (memory)
// each on every CPU alone (its thread pinned), then on all of them at once (one thread each,
// started together). A CPU's rate at once over its rate alone says what it lost to the others;
// the rates alone, how far the CPUs differ.
//
//   vcpu_probe [--seconds S] [--cpus A,B,...] [--json]
//       defaults: 0.5 s per loop and run, the CPUs this process may run on; --json prints one
//       JSON object (the same numbers) instead of the table
#include <pthread.h>
#include <sched.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

namespace {

using clock_type = std::chrono::steady_clock;
typedef double v4 __attribute__((vector_size(32)));

struct Loop {
  const char* name;
  const char* unit;
  std::size_t bytes;  // working set of the random loads (0: the arithmetic loop)
};
constexpr Loop kLoops[] = {{"fma", "Gflop/s", 0},
                           {"l2", "Gload/s", std::size_t{256} << 10},
                           {"l3", "Gload/s", std::size_t{8} << 20},
                           {"dram", "Gload/s", std::size_t{256} << 20}};

[[noreturn]] void bad(const std::string& what) {
  std::fprintf(stderr, "vcpu_probe: %s\n", what.c_str());
  std::exit(2);
}

bool pin(int cpu) {
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  return pthread_setaffinity_np(pthread_self(), sizeof set, &set) == 0;
}

// Operations per second of one loop for `seconds` on the calling thread: its data set up,
// `ready` counted up, then the loop from `start` on.
double run_loop(const Loop& loop, double seconds, std::atomic<std::size_t>& ready, const std::atomic<bool>& start) {
  std::vector<double> data(loop.bytes / sizeof(double));  // set up before the start
  for (std::size_t i = 0; i < data.size(); ++i) data[i] = static_cast<double>(i & 7);
  const std::uint64_t mask = data.empty() ? 0 : data.size() - 1;  // sizes are powers of two
  ready.fetch_add(1, std::memory_order_acq_rel);
  while (!start.load(std::memory_order_acquire)) {
  }
  const auto t0 = clock_type::now();
  double ops = 0, elapsed = 0, sink = 0;
  v4 a[10];
  for (int k = 0; k < 10; ++k) a[k] = v4{1.0 * k, 1, 2, 3};
  const v4 m = {0.999999, 0.999999, 0.999999, 0.999999}, c = {1e-7, 1e-7, 1e-7, 1e-7};
  std::uint64_t g0 = 1, g1 = 2, g2 = 3, g3 = 4;  // carried from pass to pass: new places each
  constexpr std::uint64_t A = 6364136223846793005ull, C = 1442695040888963407ull;
  do {
    if (loop.bytes) {
      // four random streams of addresses from four generators: the loads are independent of
      // each other, so their misses overlap, and of the data, so nothing waits on a sum
      double s0 = 0, s1 = 0, s2 = 0, s3 = 0;
      for (int i = 0; i < 16384; ++i) {
        g0 = g0 * A + C, g1 = g1 * A + C, g2 = g2 * A + C, g3 = g3 * A + C;
        s0 += data[(g0 >> 24) & mask];
        s1 += data[(g1 >> 24) & mask];
        s2 += data[(g2 >> 24) & mask];
        s3 += data[(g3 >> 24) & mask];
      }
      sink += s0 + s1 + s2 + s3;
      ops += 4.0 * 16384;
    } else {
      for (int i = 0; i < 100000; ++i)
        for (int k = 0; k < 10; ++k) a[k] = a[k] * m + c;
      ops += 100000.0 * 10 * 4 * 2;  // multiply-adds of 4 lanes, 2 flops each
    }
    elapsed = std::chrono::duration<double>(clock_type::now() - t0).count();
  } while (elapsed < seconds);
  for (int k = 0; k < 10; ++k) sink += a[k][0];
  if (sink == 42.4242) std::puts("");  // keeps the loops' results alive
  return ops / elapsed;
}

// The loop on each of `cpus` at once, one thread pinned to each, started when every thread's
// data is set up (one CPU: the loop on it alone).
std::vector<double> at_once(const Loop& loop, const std::vector<int>& cpus, double seconds) {
  std::vector<double> rate(cpus.size());
  std::atomic<bool> go{false};
  std::atomic<std::size_t> ready{0};
  std::vector<std::thread> ts;
  for (std::size_t i = 0; i < cpus.size(); ++i)
    ts.emplace_back([&, i] {
      if (!pin(cpus[i])) bad("cannot run on CPU " + std::to_string(cpus[i]));
      rate[i] = run_loop(loop, seconds, ready, go);
    });
  while (ready.load() < cpus.size()) std::this_thread::yield();  // every thread's data set up
  go.store(true, std::memory_order_release);
  for (auto& t : ts) t.join();
  return rate;
}

}  // namespace

int main(int argc, char** argv) {
  double seconds = 0.5;
  bool json = false;
  std::vector<int> cpus;
  cpu_set_t mine;
  if (sched_getaffinity(0, sizeof mine, &mine) != 0) bad("cannot read this process's CPUs");
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) bad(a + ": needs a value");
      return argv[++i];
    };
    if (a == "--seconds") {
      const std::string v = value();
      char* end = nullptr;
      seconds = std::strtod(v.c_str(), &end);
      if (end == v.c_str() || *end || !(seconds > 0 && seconds <= 60))
        bad("--seconds " + v + ": must be a number of seconds in (0, 60]");
    } else if (a == "--cpus") {
      const std::string v = value();
      std::size_t p = 0;
      while (p <= v.size()) {
        const std::size_t q = std::min(v.find(',', p), v.size());
        const std::string s = v.substr(p, q - p);
        char* end = nullptr;
        const long c = std::strtol(s.c_str(), &end, 10);
        if (s.empty() || *end || c < 0 || c >= CPU_SETSIZE || !CPU_ISSET(c, &mine))
          bad("--cpus " + v + ": '" + s + "' is not a CPU this process may run on");
        for (int x : cpus)
          if (x == c) bad("--cpus " + v + ": CPU " + s + " twice");
        cpus.push_back(static_cast<int>(c));
        p = q + 1;
      }
    } else if (a == "--json") {
      json = true;
    } else if (a == "--help" || a == "-h") {
      std::puts("vcpu_probe [--seconds S] [--cpus A,B,...] [--json]: each CPU's arithmetic, L2, L3 and "
                "memory rates alone and with the others busy (bench/vcpu_probe.cpp)");
      return 0;
    } else {
      bad("unknown argument " + a + " (--seconds S, --cpus A,B,..., --json)");
    }
  }
  if (cpus.empty())
    for (int c = 0; c < CPU_SETSIZE; ++c)
      if (CPU_ISSET(c, &mine)) cpus.push_back(c);

  if (json) std::printf("{\"seconds\": %g, \"cpus\": [", seconds);
  for (std::size_t i = 0; json && i < cpus.size(); ++i) std::printf("%s%d", i ? ", " : "", cpus[i]);
  if (json) std::printf("], \"loops\": {");
  if (!json) {
    std::printf("%-6s %-8s", "loop", "unit");
    for (int c : cpus) std::printf("  cpu%-2d alone", c);
    for (int c : cpus) std::printf("  cpu%-2d at once", c);
    std::printf("  at once / alone, summed\n");
  }
  bool first = true;
  for (const Loop& loop : kLoops) {
    std::vector<double> a1;
    for (int c : cpus) a1.push_back(at_once(loop, {c}, seconds)[0]);
    const std::vector<double> a2 = cpus.size() > 1 ? at_once(loop, cpus, seconds) : a1;
    double s1 = 0, s2 = 0;
    for (std::size_t i = 0; i < cpus.size(); ++i) s1 += a1[i], s2 += a2[i];
    if (json) {
      std::printf("%s\"%s\": {\"unit\": \"%s\", \"bytes\": %zu, \"alone\": [", first ? "" : ", ", loop.name,
                  loop.unit, loop.bytes);
      for (std::size_t i = 0; i < cpus.size(); ++i) std::printf("%s%.4g", i ? ", " : "", a1[i] * 1e-9);
      std::printf("], \"at_once\": [");
      for (std::size_t i = 0; i < cpus.size(); ++i) std::printf("%s%.4g", i ? ", " : "", a2[i] * 1e-9);
      std::printf("]}");
    } else {
      std::printf("%-6s %-8s", loop.name, loop.unit);
      for (double r : a1) std::printf("  %11.3g", r * 1e-9);
      for (double r : a2) std::printf("  %13.3g", r * 1e-9);
      std::printf("  %.2f\n", s2 / s1);
    }
    first = false;
  }
  if (json) std::printf("}}\n");
  return 0;
}
