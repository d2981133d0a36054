#include "granwave/core/atomic_file.hpp"

#include <unistd.h>

#include <fstream>
#include <system_error>

#include "granwave/core/errors.hpp"

namespace granwave {

std::filesystem::path temporary_path_for(const std::filesystem::path& target) {
  // The pid keeps two concurrent runs from sharing a temporary.
  return target.parent_path() /
         (".tmp." + std::to_string(::getpid()) + "." + target.filename().string());
}

void commit_file(const std::filesystem::path& tmp, const std::filesystem::path& target) {
  std::error_code ec;
  std::filesystem::rename(tmp, target, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    throw RunError("cannot rename " + tmp.string() + " to " + target.string() + ": " +
                   ec.message());
  }
}

void write_file_atomic(const std::filesystem::path& target, std::string_view text) {
  const auto tmp = temporary_path_for(target);
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw RunError("cannot write " + tmp.string());
    out.write(text.data(), static_cast<std::streamsize>(text.size()));
    out.flush();
    if (!out) {
      std::error_code ec;
      std::filesystem::remove(tmp, ec);
      throw RunError("write failed for " + tmp.string());
    }
  }
  commit_file(tmp, target);
}

}  // namespace granwave
