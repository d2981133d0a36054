// Packing files. granwave's own format (docs/dem.md):
//   line 1  "granwave-packing 2"
//   line 2  one JSON object: width, z_bot, z_top, count, volume_fraction, pressure,
//           mean_contacts, kinetic_per_disk, seed, compression_steps, relaxation_steps,
//           preparation_dt [tau], version (the three preparation keys 0 or absent for a
//           packing granwave did not prepare), payload_bytes and crc32 (CRC-32 of the rest)
//   then    little-endian binary: uint8 species[count], then double radius, x, z, vx, vz, w
//           (count values each). species: 0 mobile, 1 bottom wall, 2 top wall.
//   A 3D slab's packing is "granwave-packing 3": the header also holds depth, and the payload
//   goes on with double y, vy, wx, wz (w is the spin about y).
// read_packing also reads version 1 (no payload_bytes, crc32), and refuses a count that is
// not what the file holds, or a CRC that does not match, as bad input.
// LAMMPS data files (atom_style sphere, 2D in x-y): atom types 1 mobile, 2 bottom wall,
// 3 top wall; LAMMPS y is granwave's z. A slab's is 3D (x, y periodic, z wall-normal as
// granwave's); read_lammps_data reads 2D files only.
#pragma once

#include <filesystem>
#include <string>

#include "granwave/dem/engine.hpp"

namespace granwave::dem {

void write_packing(const std::filesystem::path& file, const Packing& p);
Packing read_packing(const std::filesystem::path& file);  // InputError if malformed

Packing read_lammps_data(const std::filesystem::path& file);
void write_lammps_data(const std::filesystem::path& file, const Packing& p);

// Either format, by content.
Packing read_any_packing(const std::filesystem::path& file);

// "compression 88.91 tau (135098 steps), relaxation 209.3 tau (318000 steps), dt 0.0006581
// tau" for a packing granwave prepared; empty for one without the preparation keys.
std::string describe_preparation(const Packing& p);

}  // namespace granwave::dem
