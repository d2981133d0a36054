// CRC-32 (IEEE 802.3, the polynomial of zlib and PNG) of byte ranges, which granwave's own
// binary files (packings, checkpoints, the driven run's frames) carry so that a truncated or
// corrupted file is refused rather than taken for a good one.
#pragma once

#include <cstddef>
#include <cstdint>

namespace granwave {

// The CRC of data[0 .. n) continued from `crc` (the CRC of the bytes before; 0 to start):
// crc32(b, crc32(a)) == crc32(a + b).
std::uint32_t crc32(const void* data, std::size_t n, std::uint32_t crc = 0);

}  // namespace granwave
