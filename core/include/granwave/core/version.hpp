// Program version and the git revision it was built from.
#pragma once

#include <string>

namespace granwave {
const std::string& version();       // e.g. "0.1.0"
const std::string& git_revision();  // `git describe` at configure time, or "unknown"
std::string version_string();       // "granwave 0.1.0 (rev abc123)"
}  // namespace granwave
