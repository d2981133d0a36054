// Packings built disk by disk for the DEM tests.
#pragma once

#include "granwave/dem/engine.hpp"

// A disk appended to a packing (walls included: species kBottomWall / kTopWall).
inline void add(granwave::dem::Packing& p, double x, double z, double vx, double vz, double r,
                granwave::dem::Species s = granwave::dem::kMobile, double w = 0) {
  p.x.push_back(x);
  p.z.push_back(z);
  p.vx.push_back(vx);
  p.vz.push_back(vz);
  p.w.push_back(w);
  p.radius.push_back(r);
  p.species.push_back(s);
}
