// The case reader on a parsed TOML table (internal to core/: toml++ is its private
// dependency), for the study reader, which makes each point's case as a table.
#pragma once

#include <string>
#include <string_view>
#include <toml++/toml.h>

#include "granwave/core/case.hpp"

namespace granwave {

Case parse_case_table(const toml::table& root, const std::string& source);
// TOML text parsed, or InputError naming `source`, the line and column, and what is wrong.
toml::table parse_toml(std::string_view text, const std::string& source);
// A value as the messages show it (strings quoted, reals in their shortest text).
std::string toml_value_text(const toml::node& n);

}  // namespace granwave
