// The engine's team of threads (dem/src/team.cpp, team() in dem/src/team.hpp): each member
// of a section runs once, on its own thread, and sees everything written before the section;
// where the engine's own team cannot take a section (nested, inside an OpenMP region, busy with
// another caller's, more threads than CPUs) an OpenMP team runs it instead.
#include <gtest/gtest.h>
#include <omp.h>
#include <sched.h>

#include <atomic>
#include <chrono>
#include <functional>
#include <set>
#include <stdexcept>
#include <thread>
#include <vector>

#include "team.hpp"

namespace {

using granwave::dem::Member;
using granwave::dem::team;

unsigned cpus() {
  cpu_set_t set;
  const unsigned c = sched_getaffinity(0, sizeof set, &set) == 0 ? static_cast<unsigned>(CPU_COUNT(&set)) : 1u;
  return std::min(c, static_cast<unsigned>(std::max(1, omp_get_thread_limit())));  // OMP_THREAD_LIMIT too
}

// Runs a section of `threads` on team() and returns, per member number, how often it ran (the
// team's size must be the same for all); `ids` gets the threads they ran on.
std::vector<int> members(int threads, std::set<std::thread::id>* ids = nullptr) {
  std::vector<std::atomic<int>> runs(static_cast<std::size_t>(threads) + 1);
  std::atomic<std::size_t> size{0};
  std::vector<std::thread::id> on(static_cast<std::size_t>(threads));
  team(threads, [&](const Member m) {
    std::size_t expected = 0;
    if (!size.compare_exchange_strong(expected, m.T) && expected != m.T) size = ~std::size_t{0};
    runs[std::min<std::size_t>(m.t, static_cast<std::size_t>(threads))]++;
    if (m.t < on.size()) on[m.t] = std::this_thread::get_id();
  });
  std::vector<int> out;
  EXPECT_NE(size.load(), ~std::size_t{0}) << "members saw different team sizes";
  for (std::size_t t = 0; t < size.load() && t < runs.size(); ++t) out.push_back(runs[t].load());
  EXPECT_EQ(runs[static_cast<std::size_t>(threads)].load(), 0) << "a member number beyond the team";
  if (ids)
    for (std::size_t t = 0; t < out.size(); ++t) ids->insert(on[t]);
  return out;
}

TEST(DemTeam, EveryMemberRunsOnceOnItsOwnThread) {
  const int T = static_cast<int>(std::min(2u, cpus()));
  if (T < 2) GTEST_SKIP() << "one CPU (or OMP_THREAD_LIMIT=1)";
  for (int section = 0; section < 2000; ++section) {  // the same workers, section after section
    std::set<std::thread::id> ids;
    const std::vector<int> runs = members(T, &ids);
    ASSERT_EQ(runs, std::vector<int>(static_cast<std::size_t>(T), 1)) << "section " << section;
    ASSERT_EQ(ids.size(), static_cast<std::size_t>(T)) << "section " << section;
  }
}

// The sections run on the engine's own threads, the same ones section after section, not on
// an OpenMP team (whose member 1 would be inside a parallel region).
TEST(DemTeam, SectionsRunOnTheSameWorkersOutsideAnyOpenMPRegion) {
  const int T = static_cast<int>(std::min(2u, cpus()));
  if (T < 2) GTEST_SKIP() << "one CPU (or OMP_THREAD_LIMIT=1)";
  std::set<std::thread::id> workers;
  for (int section = 0; section < 100; ++section) {
    std::thread::id worker;
    bool in_region = true;
    team(T, [&](const Member m) {
      if (m.t != 1) return;
      worker = std::this_thread::get_id();
      in_region = omp_in_parallel() != 0;
    });
    EXPECT_FALSE(in_region) << "section " << section;
    workers.insert(worker);
  }
  EXPECT_EQ(workers.size(), 1u);
}

// What the caller wrote before a section is seen by every member, and what the members wrote
// is seen by the caller after it (no data race: each writes its own element).
TEST(DemTeam, WritesBeforeASectionAreSeenInItAndItsWritesAfterIt) {
  const int T = static_cast<int>(std::min(2u, cpus()));
  if (T < 2) GTEST_SKIP() << "one CPU (or OMP_THREAD_LIMIT=1)";
  std::vector<long> in(4096), out(4096);
  for (long round = 0; round < 500; ++round) {
    for (std::size_t i = 0; i < in.size(); ++i) in[i] = round * 7919 + static_cast<long>(i);
    team(T, [&](const Member m) {
      std::size_t b = 0, e = 0;
      granwave::dem::thread_share(m.t, m.T, in.size(), b, e);
      for (std::size_t i = b; i < e; ++i) out[i] = 2 * in[i];
    });
    for (std::size_t i = 0; i < in.size(); ++i) ASSERT_EQ(out[i], 2 * in[i]) << "round " << round << ", item " << i;
  }
}

// A section started from within a section, and one started from inside an OpenMP region, run
// on an OpenMP team: still each member once.
TEST(DemTeam, NestedSectionsAndOuterOpenMPRegionsFallBackToOpenMP) {
  if (cpus() < 2) GTEST_SKIP() << "one CPU (or OMP_THREAD_LIMIT=1)";
  std::atomic<int> inner{0}, outer{0};
  team(2, [&](const Member) {
    outer++;
    const std::vector<int> runs = members(2);
    for (const int r : runs) EXPECT_EQ(r, 1);
    inner += static_cast<int>(runs.size());
  });
  EXPECT_EQ(outer.load(), 2);
  EXPECT_GE(inner.load(), outer.load());
#pragma omp parallel num_threads(2)
  {
    const std::vector<int> runs = members(2);
    for (const int r : runs) EXPECT_EQ(r, 1);
    EXPECT_FALSE(runs.empty());
  }
}

// Two threads of the caller's own, each running sections at once: one gets the engine's team,
// the other an OpenMP team for as long as the first holds it; neither section is lost.
TEST(DemTeam, TwoCallersAtOnceEachRunTheirSections) {
  auto caller = [](int& failures) {
    for (int s = 0; s < 300; ++s) {
      const std::vector<int> runs = members(2);
      if (runs.empty()) ++failures;
      for (const int r : runs)
        if (r != 1) ++failures;
    }
  };
  int fa = 0, fb = 0;
  std::thread a(caller, std::ref(fa)), b(caller, std::ref(fb));
  a.join();
  b.join();
  EXPECT_EQ(fa, 0);
  EXPECT_EQ(fb, 0);
}

// More threads than CPUs: an OpenMP team (the engine's would only spin against itself).
TEST(DemTeam, MoreThreadsThanCPUsStillRunEveryMember) {
  const int T = static_cast<int>(cpus()) + 2;
  const std::vector<int> runs = members(T);
  ASSERT_FALSE(runs.empty());
  for (const int r : runs) EXPECT_EQ(r, 1);
}

// An exception from the caller's member reaches the caller once the other members are done
// (they may still be using the section's data); the team then takes the next section.
TEST(DemTeam, AnExceptionFromTheCallersMemberIsRethrownAfterTheOthersFinish) {
  const int T = static_cast<int>(std::min(2u, cpus()));
  if (T < 2) GTEST_SKIP() << "one CPU (or OMP_THREAD_LIMIT=1)";
  std::atomic<int> finished{0};
  EXPECT_THROW(team(T,
                    [&](const Member m) {
                      if (m.t == 0) throw std::runtime_error("member 0");
                      std::this_thread::sleep_for(std::chrono::milliseconds(20));
                      finished++;
                    }),
               std::runtime_error);
  EXPECT_EQ(finished.load(), T - 1);
  EXPECT_EQ(members(T), std::vector<int>(static_cast<std::size_t>(T), 1));
}

// After a long idle spell (workers asleep) a section still starts and runs every member.
TEST(DemTeam, WorkersWakeAfterSleeping) {
  const int T = static_cast<int>(std::min(2u, cpus()));
  if (T < 2) GTEST_SKIP() << "one CPU (or OMP_THREAD_LIMIT=1)";
  for (int round = 0; round < 3; ++round) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));  // past the spins and yields
    EXPECT_EQ(members(T), std::vector<int>(static_cast<std::size_t>(T), 1)) << "round " << round;
  }
}

}  // namespace
