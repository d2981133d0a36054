// The split of the pairs and the disks over the threads, by shares that follow each thread's
// measured speed.
#include "engine_kernels.hpp"

#include <algorithm>
#include <cmath>
#include <vector>
#include "granwave/core/errors.hpp"
#include "team.hpp"

namespace granwave::dem {

void Engine::set_thread_shares(const std::vector<double>& pairs, const std::vector<double>& disks) {
  const auto T = static_cast<std::size_t>(threads_);
  if (pairs.size() != T || disks.size() != T) throw InputError("set_thread_shares: one share per thread");
  pair_balance_.share = pairs;
  disk_balance_.share = disks;
}

void Engine::thread_range(bool disks, std::size_t items, std::size_t t, std::size_t team, std::size_t& b,
                          std::size_t& e) const {
  const std::vector<double>& s = (disks ? disk_balance_ : pair_balance_).share;
  if (team != s.size()) {  // a smaller team than asked, or before the first step
    thread_share(t, team, items, b, e);
    return;
  }
  b = Balance::share_cut(s, t, items, 1);
  e = std::max(b, Balance::share_cut(s, t + 1, items, 1));
}

// Where thread t's range of `items` starts when the threads take them by `share`, cut on a
// multiple of `align` (t = share.size(): items).
std::size_t Engine::Balance::share_cut(const std::vector<double>& share, std::size_t t, std::size_t items,
                                       std::size_t align) {
  if (t == 0) return 0;
  if (t >= share.size()) return items;
  double acc = 0;
  for (std::size_t u = 0; u < t; ++u) acc += share[u];
  const std::size_t groups = (items + align - 1) / align;
  return std::min(items, static_cast<std::size_t>(std::llround(acc * static_cast<double>(groups))) * align);
}

// The split of n items over T threads by shares (equal at first), cut on multiples of `align`.
void Engine::Balance::cuts(std::size_t items, std::size_t align, std::size_t T) {
  if (share.size() != T) share.assign(T, 1.0 / static_cast<double>(T));
  seconds.assign(T, 0.0);
  cut.resize(T + 1);
  for (std::size_t t = 0; t <= T; ++t) cut[t] = t == 0 ? 0 : std::max(cut[t - 1], share_cut(share, t, items, align));
}

// After a parallel section: each thread's speed (items per second) this time, and the shares
// moved a tenth of the way to the ones that would have made every thread finish together. The
// shares only decide who computes what: each item's result does not depend on them.
void Engine::Balance::update() {
  const std::size_t T = share.size();
  if (T < 2) return;
  const auto speed = [&](std::size_t t) { return static_cast<double>(cut[t + 1] - cut[t]) / seconds[t]; };
  double total = 0;
  for (std::size_t t = 0; t < T; ++t) {
    if (cut[t + 1] <= cut[t]) {  // a thread with nothing (set so, or too few items): back towards equal
      for (double& v : share) v = 0.9 * v + 0.1 / static_cast<double>(T);
      return;
    }
    if (!(seconds[t] > 0)) return;  // a coarse clock: keep
    total += speed(t);
  }
  double norm = 0;
  for (std::size_t t = 0; t < T; ++t) {
    // at least a twentieth of an equal share each, so that every thread keeps measuring
    share[t] = std::max(0.05 / static_cast<double>(T), 0.9 * share[t] + 0.1 * speed(t) / total);
    norm += share[t];
  }
  for (double& v : share) v /= norm;
}

}  // namespace granwave::dem
