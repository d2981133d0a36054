// granwave against LAMMPS on the same driven packings, in one Google Benchmark run: whole
// runs of both codes (each a process of its own, as a user runs it), alternating, at 10,000
// and 40,000 disks on one and two workers. LAMMPS runs the shared deck
// (../shared/anchors/lammps: pair_style granular hooke + linear_nohistory, the same packing,
// drive and steps); granwave runs `granwave dem bench/lammps_N<N>.toml` (the deck's law and
// drive, field sampling on). The time of a run is its own loop's, as each code reports it
// (LAMMPS' "Loop time", granwave's wall_seconds), so start-up and file output are outside
// both; the counter particle_steps_per_s is N * steps / that time.
//
// The order is the side-by-side script's (bench/dem_vs_lammps.sh, which runs this program):
// for each size, for one worker and two, each repeat a LAMMPS run and then a granwave run, so
// each pair saw the same machine. One-worker runs of both codes are pinned to one CPU
// (--pin-cpu, default 0; -1 for none): this VM's two vCPUs differ by up to 30-50 % at times.
// So each one-worker repeat also runs granwave pinned to another CPU (--other-cpu, default the
// first other CPU this process may run on; -1 for none), recorded as "granwave_other_cpu":
// two threads against the sum of the two CPUs' one-thread rates tells the code's parallel
// efficiency from a difference between the CPUs, which two threads against one cannot. And
// right after each two-thread granwave run, two one-thread granwave runs at once, one on each
// of those CPUs ("granwave_pair", its rate the two runs' rates added): what the two CPUs do
// together at that moment with no synchronisation at all. Not a strict ceiling: the two runs
// keep two working sets in the shared last-level cache, where a two-thread run keeps one
// (bench/vcpu_probe measures that cache's sharing; bench/NOTES.md, "What the two vCPUs are").
//
//   bench_vs_lammps [--reps R] [--deck DIR] [--granwave PATH] [--pin-cpu C] [--other-cpu C]
//                   [benchmark flags]
//
// Every run's time is the benchmark's manual time (UseManualTime, one iteration), so the
// JSON reporter (--benchmark_out=FILE --benchmark_out_format=json) records each run.
#include <benchmark/benchmark.h>
#include <sched.h>

#include <algorithm>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

struct Setup {
  fs::path deck, granwave, source, work;
  int pin_cpu = 0;
  int other_cpu = -1;  // -1: no run on another CPU
  bool taskset = false;
};
Setup setup;

struct Size {
  int n, width, steps;  // the deck's N, L and the steps of one run (as bench/dem_vs_lammps.sh)
};
constexpr Size kSizes[] = {{10000, 125, 5000}, {40000, 250, 2000}};

std::string quote(const fs::path& p) { return "'" + p.string() + "'"; }

// INT or TERM (a kill, bench/dem_vs_lammps.sh stopped): the run under way is stopped with it
// when the signal reaches its process group (bench/waited.sh sends it to every descendant),
// no further run starts, and the scratch copy of the deck is removed before the exit.
volatile std::sig_atomic_t stop_signal = 0;
extern "C" void on_stop(int sig) { stop_signal = sig; }

// What a failed run's error says: a signal's stop, or the failure.
std::string failure(const std::string& what) { return stop_signal != 0 ? "stopped by a signal" : what; }

// A command's standard output, and its exit status (0: success; -1 once a signal has come).
int capture(const std::string& command, std::string& out) {
  out.clear();
  if (stop_signal != 0) return -1;
  FILE* f = popen(command.c_str(), "r");
  if (f == nullptr) return -1;
  char buf[4096];
  std::size_t got = 0;
  while ((got = std::fread(buf, 1, sizeof buf, f)) > 0) out.append(buf, got);
  return pclose(f);
}

bool on_path(const std::string& program) {
  std::string out;
  return capture("command -v " + program + " 2>/dev/null", out) == 0 && !out.empty();
}

std::string pin(int workers, int cpu = setup.pin_cpu) {
  return workers == 1 && setup.taskset && cpu >= 0 ? "taskset -c " + std::to_string(cpu) + " " : "";
}

// The CPUs this process may run on (none if they cannot be read).
cpu_set_t affinity() {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof set, &set) != 0) CPU_ZERO(&set);
  return set;
}

bool may_run_on(int cpu) {
  const cpu_set_t set = affinity();
  return cpu >= 0 && cpu < CPU_SETSIZE && CPU_ISSET(cpu, &set);
}

// The first CPU this process may run on other than `not_this`, or -1.
int first_other_cpu(int not_this) {
  const cpu_set_t set = affinity();
  for (int c = 0; c < CPU_SETSIZE; ++c)
    if (c != not_this && CPU_ISSET(c, &set)) return c;
  return -1;
}

// LAMMPS' loop time [s] from its log ("Loop time of T on P procs for S steps with N atoms"),
// or a negative value.
double lammps_loop_seconds(const fs::path& log) {
  std::ifstream in(log);
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("Loop time of ", 0) == 0) return std::strtod(line.c_str() + 13, nullptr);
  return -1;
}

// The value of "key": in a JSON text (granwave's flat --json summary), or a negative value.
double json_number(const std::string& text, const std::string& key) {
  const auto at = text.find("\"" + key + "\":");
  if (at == std::string::npos) return -1;
  return std::strtod(text.c_str() + at + key.size() + 3, nullptr);
}

void report(benchmark::State& state, const Size& s, double seconds) {
  state.SetIterationTime(seconds);
  state.counters["particle_steps_per_s"] = static_cast<double>(s.n) * s.steps / seconds;
  state.counters["particles"] = s.n;
  state.counters["steps"] = s.steps;
}

void run_lammps(benchmark::State& state, Size s, int workers, int repeat) {
  const fs::path log = setup.work / ("log." + std::to_string(s.n) + "." + std::to_string(workers) + "." + std::to_string(repeat));
  const std::string lmp = workers == 1 ? pin(1) + "lmp"
                                       : "mpirun --allow-run-as-root --oversubscribe -np " + std::to_string(workers) + " lmp";
  const std::string cmd = "cd " + quote(setup.work) + " && OMP_NUM_THREADS=1 " + lmp + " -in run_driven.in -var N " +
                          std::to_string(s.n) + " -var L " + std::to_string(s.width) + " -var nsteps " +
                          std::to_string(s.steps) + " -log " + quote(log) + " -screen none > /dev/null 2>&1";
  for (auto _ : state) {
    std::string out;
    const int rc = capture(cmd, out);
    const double t = lammps_loop_seconds(log);
    if (rc != 0 || !(t > 0)) {
      state.SkipWithError(failure("LAMMPS failed (exit status " + std::to_string(rc) + "; log " + log.string() + ")").c_str());
      return;
    }
    report(state, s, t);
  }
}

std::string granwave_command(const Size& s, int workers, int cpu, const std::string& out) {
  const std::string n = std::to_string(s.n);
  return pin(workers, cpu) + quote(setup.granwave) + " dem " + quote(setup.source / "bench" / ("lammps_N" + n + ".toml")) +
         " --out " + quote(setup.work / out) + " --packing " + quote(setup.work / "data" / ("packed_N" + n + ".data")) +
         " --steps " + std::to_string(s.steps) + " --threads " + std::to_string(workers) + " --json 2>/dev/null";
}

std::string read_text(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void run_granwave(benchmark::State& state, Size s, int workers, int cpu = setup.pin_cpu) {
  const std::string cmd = granwave_command(s, workers, cpu, "gw");
  for (auto _ : state) {
    std::string out;
    const int rc = capture(cmd, out);
    const double t = json_number(out, "wall_seconds");
    if (rc != 0 || !(t > 0)) {
      state.SkipWithError(failure("granwave failed (exit status " + std::to_string(rc) + "): " + cmd).c_str());
      return;
    }
    report(state, s, t);
  }
}

// Two one-thread runs at once, on the pinned and the other CPU; the rate is theirs added.
void run_granwave_pair(benchmark::State& state, Size s) {
  const fs::path ja = setup.work / "pair_a.json", jb = setup.work / "pair_b.json";
  const std::string cmd = granwave_command(s, 1, setup.pin_cpu, "gw_a") + " > " + quote(ja) + " & a=$!; " +
                          granwave_command(s, 1, setup.other_cpu, "gw_b") + " > " + quote(jb) +
                          " & b=$!; wait $a; ra=$?; wait $b; rb=$?; [ $ra = 0 ] && [ $rb = 0 ]";
  for (auto _ : state) {
    std::error_code ec;
    fs::remove(ja, ec);  // no earlier run's summary read as this one's
    fs::remove(jb, ec);
    std::string out;
    const int rc = capture(cmd, out);
    const double ta = json_number(read_text(ja), "wall_seconds"), tb = json_number(read_text(jb), "wall_seconds");
    if (rc != 0 || !(ta > 0) || !(tb > 0)) {
      state.SkipWithError(failure("granwave failed (two runs at once; exit status " + std::to_string(rc) + "): " + cmd).c_str());
      return;
    }
    const double work = static_cast<double>(s.n) * s.steps;
    report(state, s, std::max(ta, tb));
    state.counters["particle_steps_per_s"] = work / ta + work / tb;  // the two runs' rates added
    state.counters["particle_steps_per_s_pinned_cpu"] = work / ta;
    state.counters["particle_steps_per_s_other_cpu"] = work / tb;
  }
}

[[noreturn]] void usage(const std::string& why) {
  std::cerr << "bench_vs_lammps: " << why
            << "\nusage: bench_vs_lammps [--reps R] [--deck DIR] [--granwave PATH] [--pin-cpu C] [--other-cpu C] [benchmark flags]\n";
  std::exit(2);
}

// A flag's whole value as an integer >= least, or the usage message naming flag, value and rule.
int integer_flag(const std::string& flag, const char* value, int least) {
  char* end = nullptr;
  const long v = std::strtol(value, &end, 10);
  if (end == value || *end != '\0' || v < least || v > 1'000'000)
    usage(flag + " " + value + ": must be a whole number >= " + std::to_string(least));
  return static_cast<int>(v);
}

}  // namespace

int main(int argc, char** argv) {
  int reps = 2;
  bool other_given = false;
  setup.source = GRANWAVE_SOURCE_DIR;
  setup.deck = setup.source / ".." / "shared" / "anchors" / "lammps";
  setup.granwave = GRANWAVE_BINARY;
  // Our flags first; the rest (--benchmark_*) go to Google Benchmark.
  std::vector<char*> rest{argv[0]};
  for (int a = 1; a < argc; ++a) {
    const std::string f = argv[a];
    const bool has_value = a + 1 < argc;
    if ((f == "--reps" || f == "--deck" || f == "--granwave" || f == "--pin-cpu" || f == "--other-cpu") && !has_value)
      usage(f + " needs a value");
    if (f == "--reps") {
      reps = integer_flag(f, argv[++a], 1);
    } else if (f == "--deck") {
      setup.deck = argv[++a];
    } else if (f == "--granwave") {
      setup.granwave = argv[++a];
    } else if (f == "--pin-cpu") {
      setup.pin_cpu = integer_flag(f, argv[++a], -1);  // -1: no pinning
    } else if (f == "--other-cpu") {
      setup.other_cpu = integer_flag(f, argv[++a], -1);  // -1: none
      other_given = true;
    } else {
      rest.push_back(argv[a]);
    }
  }
  for (const char* need : {"run_driven.in", "params.in", "data/packed_N10000.data", "data/packed_N40000.data"})
    if (!fs::exists(setup.deck / need)) usage("the LAMMPS deck has no " + (setup.deck / need).string() + " (--deck DIR)");
  if (!fs::exists(setup.granwave)) usage("no granwave program at " + setup.granwave.string() + " (--granwave PATH)");
  if (!on_path("lmp") || !on_path("mpirun")) usage("lmp or mpirun is not installed: bash scripts/install-deps.sh --bench");
  setup.taskset = on_path("taskset");
  if (!other_given) setup.other_cpu = setup.taskset && setup.pin_cpu >= 0 ? first_other_cpu(setup.pin_cpu) : -1;
  if (setup.other_cpu >= 0) {
    if (!setup.taskset || setup.pin_cpu < 0) usage("--other-cpu needs the one-worker runs pinned (--pin-cpu C and taskset)");
    if (setup.other_cpu == setup.pin_cpu) usage("--other-cpu " + std::to_string(setup.other_cpu) + ": must differ from --pin-cpu");
    if (!may_run_on(setup.other_cpu))
      usage("--other-cpu " + std::to_string(setup.other_cpu) + ": not a CPU this process may run on (see taskset -p $$)");
  }
  if (setup.pin_cpu >= 0 && setup.taskset && !may_run_on(setup.pin_cpu))
    usage("--pin-cpu " + std::to_string(setup.pin_cpu) + ": not a CPU this process may run on (see taskset -p $$)");

  struct sigaction stop {};
  stop.sa_handler = on_stop;
  sigemptyset(&stop.sa_mask);
  stop.sa_flags = SA_RESTART;  // the run under way is read to its end (or its stop)
  sigaction(SIGINT, &stop, nullptr);
  sigaction(SIGTERM, &stop, nullptr);
  // A scratch copy of the deck (LAMMPS writes its logs beside it; granwave its run there).
  char tmpl[] = "/tmp/bench_vs_lammps.XXXXXX";
  if (mkdtemp(tmpl) == nullptr) usage("cannot make a scratch directory in /tmp");
  setup.work = tmpl;
  fs::create_directories(setup.work / "data");
  for (const char* f : {"run_driven.in", "params.in"}) fs::copy_file(setup.deck / f, setup.work / f);
  for (const char* f : {"packed_N10000.data", "packed_N40000.data"}) fs::copy_file(setup.deck / "data" / f, setup.work / "data" / f);

  for (const Size& s : kSizes)
    for (int w : {1, 2})
      for (int r = 1; r <= reps; ++r) {
        const std::string tail = "/N:" + std::to_string(s.n) + "/workers:" + std::to_string(w) + "/repeat:" + std::to_string(r);
        benchmark::RegisterBenchmark(("lammps" + tail).c_str(), [s, w, r](benchmark::State& st) { run_lammps(st, s, w, r); })
            ->UseManualTime()->Iterations(1)->Unit(benchmark::kSecond);
        benchmark::RegisterBenchmark(("granwave" + tail).c_str(), [s, w](benchmark::State& st) { run_granwave(st, s, w); })
            ->UseManualTime()->Iterations(1)->Unit(benchmark::kSecond);
        if (w == 2 && setup.other_cpu >= 0)
          benchmark::RegisterBenchmark(("granwave_pair" + tail).c_str(), [s](benchmark::State& st) { run_granwave_pair(st, s); })
              ->UseManualTime()->Iterations(1)->Unit(benchmark::kSecond);
        if (w == 1 && setup.other_cpu >= 0)
          benchmark::RegisterBenchmark(("granwave_other_cpu" + tail).c_str(),
                                       [s](benchmark::State& st) { run_granwave(st, s, 1, setup.other_cpu); })
              ->UseManualTime()->Iterations(1)->Unit(benchmark::kSecond);
      }
  int bargc = static_cast<int>(rest.size());
  benchmark::Initialize(&bargc, rest.data());
  if (benchmark::ReportUnrecognizedArguments(bargc, rest.data())) return 2;
  benchmark::AddCustomContext("one_worker_runs_pinned", setup.taskset && setup.pin_cpu >= 0 ? "cpu " + std::to_string(setup.pin_cpu) : "no");
  benchmark::AddCustomContext("granwave_other_cpu_runs_pinned", setup.other_cpu >= 0 ? "cpu " + std::to_string(setup.other_cpu) : "none");
  benchmark::AddCustomContext("granwave", setup.granwave.string());
  benchmark::AddCustomContext("lammps_deck", fs::weakly_canonical(setup.deck).string());
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  fs::remove_all(setup.work);
  if (stop_signal != 0) {
    std::cerr << "bench_vs_lammps: stopped by signal " << stop_signal << "; the runs made so far are in the output\n";
    return 128 + stop_signal;
  }
  return 0;
}
