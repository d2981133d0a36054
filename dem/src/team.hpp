// Threads of the engine and the sampler (internal to dem/): a team that runs one body per
// thread, a spinning barrier and static splits of a range.
#pragma once

#include <omp.h>

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <thread>
#include <type_traits>

namespace granwave::dem {

// A thread of a team: its number t and the team's size T.
struct Member {
  std::size_t t, T;
};

using TeamFn = void (*)(void*, Member);
// Runs fn(arg, Member{t, T}) for t = 0 .. T - 1 on the engine's own team of threads (team.cpp),
// t = 0 on the calling thread, and returns true; or returns false, having run nothing, where
// that team cannot: called from within one of its sections or from inside an OpenMP region,
// while another thread's section runs on it, or for more threads than the process has CPUs
// or than OMP_THREAD_LIMIT allows.
bool run_on_pool(unsigned threads, TeamFn fn, void* arg);

// Runs body(Member) on a team of `threads` threads: the engine's own (run_on_pool), or else an
// OpenMP team (fewer threads if the runtime gives fewer: OMP_THREAD_LIMIT, nesting); for one
// thread, directly on the calling one. libgomp makes a futex system call at the start and end
// of every parallel region and at every barrier, even for a team of one, which the engine's
// own team and the direct call avoid. The body must take its thread number and team size from the Member, not from
// omp_get_thread_num(): called directly from inside someone else's parallel region (engines
// run side by side), those are that region's, and on the engine's own team there are none.
template <class F>
inline void team(int threads, F&& body) {
  if (threads <= 1) {
    body(Member{0, 1});
    return;
  }
  using B = std::remove_reference_t<F>;
  const TeamFn call = [](void* b, Member m) { (*static_cast<B*>(b))(m); };
  if (run_on_pool(static_cast<unsigned>(threads), call, const_cast<void*>(static_cast<const void*>(&body)))) return;
#pragma omp parallel num_threads(threads)
  body(Member{static_cast<std::size_t>(omp_get_thread_num()), static_cast<std::size_t>(omp_get_num_threads())});
}

// One round of a thread's wait: a pause while round < spins, else a yield of its core (with
// more threads than cores, or other jobs, a thread that only spun would hold the core the one
// it waits for needs). The spinning barrier and the engine's team (team.cpp) wait so.
inline void wait_round(unsigned round, unsigned spins) {
  if (round < spins) {
#if defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();
#endif
  } else {
    std::this_thread::yield();
  }
}

// A barrier for the threads of one parallel region that only spins: libgomp's barrier makes a
// futex system call each time (a wake, even when no thread sleeps), a costly kernel entry on a
// virtual machine.
// wait(T) returns once T threads have called it; everything written before it is visible
// after it. After kSpins rounds of spinning a waiting thread yields its core at each round:
// with more threads than cores (--threads above the core count, or other jobs) a thread that
// only spun would hold the core the last one needs.
class alignas(64) SpinBarrier {
 public:
  void wait(unsigned threads) {
    if (threads <= 1) return;
    const unsigned g = generation_.load(std::memory_order_relaxed);
    if (count_.fetch_add(1, std::memory_order_acq_rel) + 1 == threads) {
      count_.store(0, std::memory_order_relaxed);
      generation_.store(g + 1, std::memory_order_release);
      return;
    }
    for (unsigned round = 0; generation_.load(std::memory_order_acquire) == g; ++round) wait_round(round, kSpins);
  }

 private:
  static constexpr unsigned kSpins = 256;
  std::atomic<unsigned> count_{0};
  alignas(64) std::atomic<unsigned> generation_{0};
};

// Thread t's share [b, e) of n items in a static split over T threads.
inline void thread_share(std::size_t t, std::size_t T, std::size_t n, std::size_t& b, std::size_t& e) {
  b = n * t / T;
  e = n * (t + 1) / T;
}
// The same split with every boundary but the last at a multiple of `align` items.
inline void thread_share_aligned(std::size_t t, std::size_t T, std::size_t n, std::size_t align, std::size_t& b,
                                 std::size_t& e) {
  const std::size_t groups = (n + align - 1) / align;
  b = std::min(n, groups * t / T * align);
  e = t + 1 == T ? n : std::min(n, groups * (t + 1) / T * align);
}

}  // namespace granwave::dem
