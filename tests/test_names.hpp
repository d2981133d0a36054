// Readable names for tests parameterised by the top boundary condition.
#pragma once

#include <gtest/gtest.h>

#include <string>

#include "granwave/core/case.hpp"

inline std::string top_boundary_name(const ::testing::TestParamInfo<granwave::TopBoundary>& info) {
  return std::string(granwave::to_string(info.param));
}
