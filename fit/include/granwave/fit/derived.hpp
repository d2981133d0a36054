// Quantities the letter derives from c and D (docs/physics.md §8), in model units unless noted.
#pragma once

namespace granwave::fit {

struct Reference {
  double width_d = 250;               // L [d]
  double diameter_mm = 6;             // d_phys
  double reference_frequency_hz = 30; // f_p
  double kn = 4000;                   // normal stiffness [m g / d]
  int dimension = 2;                  // 3: a slab of spheres
};

// Longitudinal speed of the spring network of touching particles, in model units: the
// triangular lattice's c_L = d sqrt(9 kn / (8 m)) for disks; for spheres the fcc lattice's with
// nearest-neighbour springs (C11 = 2 kn / a, C12 = C44 = kn / a, a = sqrt(2) d), Voigt-averaged
// to an isotropic solid (lambda = mu = 0.8 kn / a), c_L = d sqrt(6 kn / (5 m)).
double spring_network_speed(const Reference& r);
// c* = sqrt(E / ((1 - sigma^2) rho)) in model units, from Young's modulus [Pa], Poisson's
// ratio and density [kg/m^3].
double material_speed(const Reference& r, double youngs_pa, double poisson, double density);
// Transport mean free path l = 3 D / v_e [L].
inline double mean_free_path(double D, double v_e) { return 3.0 * D / v_e; }

}  // namespace granwave::fit
