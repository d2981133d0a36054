// The engine's own team of threads (team.hpp, team()): workers that stay between parallel
// sections and wait for the next by spinning, so that starting and ending a section makes no
// system call. libgomp's regions make a futex system call at each start and end (a wake, even
// when no thread sleeps), which on a virtual machine is a costly kernel entry.
#include <omp.h>
#include <sched.h>

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

#include "simd.hpp"
#include "team.hpp"

namespace granwave::dem {
namespace {

thread_local bool in_team = false;  // the calling thread is running a section of the pool's

// The CPUs this process may run on: a team larger than that would only spin against itself.
unsigned usable_cpus() {
  cpu_set_t set;
  if (sched_getaffinity(0, sizeof set, &set) == 0) return static_cast<unsigned>(CPU_COUNT(&set));
  return std::max(1u, std::thread::hardware_concurrency());
}

class Pool {
 public:
  ~Pool() {
    {
      std::lock_guard<std::mutex> g(sleep_mutex_);
      stop_.store(true, std::memory_order_seq_cst);
      generation_.fetch_add(1, std::memory_order_seq_cst);
    }
    wake_.notify_all();
    for (std::thread& t : workers_) t.join();
  }

  bool run(unsigned T, TeamFn fn, void* arg) {
    if (in_team || omp_in_parallel() || T > cpus_ || T > thread_limit_) return false;
    std::unique_lock<std::mutex> busy(busy_, std::try_to_lock);  // another caller's section: OpenMP's
    if (!busy.owns_lock()) return false;
    while (workers_.size() + 1 < T) {
      const auto w = static_cast<unsigned>(workers_.size());
      const unsigned seen = generation_.load(std::memory_order_relaxed);  // the next section is its first
      workers_.emplace_back([this, w, seen] { work(w, seen); });
    }
    fn_ = fn;
    arg_ = arg;
    size_ = T;
    acks_.store(0, std::memory_order_relaxed);
    generation_.fetch_add(1, std::memory_order_seq_cst);  // publishes fn_, arg_ and size_
    if (sleepers_.load(std::memory_order_seq_cst) > 0) {
      std::lock_guard<std::mutex> g(sleep_mutex_);
      wake_.notify_all();
    }
    in_team = true;
    std::exception_ptr error;
    try {
      fn(arg, Member{0, T});
    } catch (...) {
      error = std::current_exception();  // after the workers are done with the section's data
    }
    in_team = false;
    const auto all = static_cast<unsigned>(workers_.size());
    for (unsigned round = 0; acks_.load(std::memory_order_acquire) != all; ++round) wait_round(round, kSpins);
    if (error) std::rethrow_exception(error);
    return true;
  }

 private:
  // Every worker acknowledges every section (those beyond its size at once), so that none can
  // still be reading one section's fn_ and size_ when the next is published.
  void work(unsigned w, unsigned seen) {
    for (;;) {
      unsigned g = 0;
      for (unsigned s = 0; (g = generation_.load(std::memory_order_acquire)) == seen; ++s) {
        if (s < kSpins + kYields) {
          wait_round(s, kSpins);
        } else {  // idle for long (the run is elsewhere): sleep until the next section
          sleepers_.fetch_add(1, std::memory_order_seq_cst);
          {
            std::unique_lock<std::mutex> l(sleep_mutex_);
            wake_.wait(l, [&] { return generation_.load(std::memory_order_seq_cst) != seen; });
          }
          sleepers_.fetch_sub(1, std::memory_order_seq_cst);
          s = 0;
        }
      }
      seen = g;
      if (stop_.load(std::memory_order_acquire)) return;
      if (w + 1 < size_) {
        in_team = true;
        fn_(arg_, Member{w + 1, size_});  // an exception here ends the program, as in an OpenMP region
        in_team = false;
      }
      acks_.fetch_add(1, std::memory_order_release);
    }
  }

  // Long enough a spin (tens of microseconds) to span the gaps between a run's sections, so
  // that a worker does not leave its spin between steps.
  static constexpr unsigned kSpins = 4096;
  static constexpr unsigned kYields = 1024;
  const unsigned cpus_ = usable_cpus();
  // OMP_THREAD_LIMIT, which users may have set to cap every team: OpenMP's then gives fewer.
  const unsigned thread_limit_ = static_cast<unsigned>(std::max(1, omp_get_thread_limit()));
  std::mutex busy_;
  std::vector<std::thread> workers_;
  TeamFn fn_ = nullptr;
  void* arg_ = nullptr;
  std::size_t size_ = 0;
  alignas(64) std::atomic<unsigned> generation_{0};
  alignas(64) std::atomic<unsigned> acks_{0};
  alignas(64) std::atomic<unsigned> sleepers_{0};
  std::atomic<bool> stop_{false};
  std::mutex sleep_mutex_;
  std::condition_variable wake_;
};

}  // namespace

bool run_on_pool(unsigned threads, TeamFn fn, void* arg) {
  static Pool pool;
  return pool.run(threads, fn, arg);
}

}  // namespace granwave::dem
