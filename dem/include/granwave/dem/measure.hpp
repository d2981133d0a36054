// Measurement: per-particle quantities -> cells -> time windows (docs/physics.md §5). Reads the
// engine's state and its per-disk contact sums (Engine::contact_sums); the engine knows
// nothing of it.
//
// Per mobile disk i (sums over its contacts j):
//   elastic energy  e_i = sum_j (1/2)(1/2) k_n delta_ij^2   (half of each spring; a wall contact's
//                                                            other half belongs to the wall)
//   kinetic energy  k_i = m v^2 / 2 + I w^2 / 2
//   force           f_i = sum_j |F_ij|
//   stress moment   s_i = sum_j (1/2) r_ij (x) F_ij,  r_ij = r_i - r_j, F_ij the force on i
// Cells: nx x nz over [0, L) x [z_lo, z_hi) (the walls' inner envelopes at rest); a disk
// belongs to the cell of its centre. Per sample, a cell's E, K, F are means over its disks,
// T = <e^2> - <e>^2 (the variance: the letter prints minus it), and the contact stress is
// sigma = (1/A_cell) sum_i s_i (compression positive). A window's value is the mean over its
// samples in which the cell held a disk.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "granwave/core/fields.hpp"
#include "granwave/dem/engine.hpp"

namespace granwave::dem {

// One sample's per-particle values from any source (an engine, another code's dump): arrays of
// n, in any order. A particle of inv_mass 0 is a wall's and stays out of the cells.
struct ParticleValues {
  std::size_t n = 0;
  const double *x = nullptr, *z = nullptr, *inv_mass = nullptr;
  const double *e = nullptr, *k = nullptr, *f = nullptr, *sxx = nullptr, *sxz = nullptr, *szz = nullptr;
};

class FieldSampler {
 public:
  static const std::vector<FieldSpec>& specs();  // E, T, K, F, sxx, sxz, szz

  FieldSampler(std::size_t nx, std::size_t nz, double width, double z_lo, double z_hi);
  void sample(const Engine& e);
  // One sample of weight w (the time it stands for, in any unit): a window's value is then its
  // samples' weighted mean. Serial; the engine's overload gives the same cell sums in the same
  // order for its disks (weight 1). reduce, where given, is applied to the sample's cell sums
  // (per cell: count, e, e^2, k, f, sxx, sxz, szz) before they become means: under MPI, each
  // rank samples its own particles and reduce adds the sums over the ranks.
  void sample(const ParticleValues& p, double weight = 1.0,
              const std::function<void(std::vector<double>&)>& reduce = {});
  // Window means, one nz*nx frame per field (specs() order); resets the accumulators.
  void finish_window(std::vector<std::vector<double>>& frames);
  [[nodiscard]] std::size_t samples() const { return samples_; }

 private:
  std::size_t nx_, nz_;
  double width_, z_lo_, z_hi_, area_;
  std::size_t samples_ = 0;
  std::vector<double> sums_;     // per-sample cell sums
  std::vector<std::int32_t> cell_;  // cell of each slot in this sample (-1: a wall disk)
  std::vector<std::int32_t> block_lo_, block_hi_;  // per block of slots: its least and largest cell
  std::vector<double> acc_;      // per cell: the window's sums of its 7 fields, then its samples
                                 // with a disk (their weights)

  // Adds cells [c0, c1) of this sample's sums (sums_) to the window's, with weight w.
  void accumulate(std::size_t c0, std::size_t c1, double w);
};

// A particle snapshot as VTK XML PolyData (.vtp: ParaView, VisIt, meshio), one vertex per disk
// (walls' too), in the engine's slot order, the values exact (raw appended binary): point data
// radius, id, species (0 mobile, 1 bottom wall, 2 top wall), velocity and force (the net force,
// as 3-vectors with z = 0), spin, contact_force_sum (sum_j |F_ij|) and force_over_mean (it over
// the mobile disks' mean), elastic and kinetic energy; the time in tau as field data TimeValue.
void write_snapshot_vtp(const std::string& file, const Engine& e);
// DIR/snapshots.pvd: the collection of DIR's snapshot_<step>.vtp, in step order, each at its
// time step * dt (tau), for ParaView's time controls. Made again from the folder after each
// snapshot, so a resumed run's collection holds every snapshot once.
void write_snapshot_collection(const std::filesystem::path& dir, double dt);

}  // namespace granwave::dem
