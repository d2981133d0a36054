// GoogleTest main that brings PETSc up once for the whole process (single rank).
#include <gtest/gtest.h>

#include "granwave/continuum/solver.hpp"

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  char arg0[] = "granwave_tests";
  char* args[] = {arg0, nullptr};
  granwave::continuum::PetscSession petsc(1, args);
  return RUN_ALL_TESTS();
}
