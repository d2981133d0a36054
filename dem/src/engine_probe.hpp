// Read access to the engine's internal tables for the tests that check the code paths they
// select (internal to dem/ and its tests; users read the views in engine.hpp).
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "granwave/dem/engine.hpp"

namespace granwave::dem {

struct EngineProbe {
  // Pairs in the ring of shares from which the force kernel makes the contact sums on one
  // thread (EngineParams::contact_ring_bytes); 0: they are made in a pass of their own.
  static std::size_t contact_ring(const Engine& e) { return e.ring_size_; }
  // Per slot, 1 where a side has more pairs than the sums' table holds.
  static std::span<const std::uint8_t> sum_overflow(const Engine& e) { return e.sum_overflow_; }
};

}  // namespace granwave::dem
