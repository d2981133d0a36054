#include "granwave/core/atomic_file.hpp"

#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <system_error>

#include "granwave/core/errors.hpp"

namespace granwave {

std::filesystem::path temporary_path_for(const std::filesystem::path& target) {
  // The pid keeps two concurrent runs from sharing a temporary.
  return target.parent_path() /
         (".tmp." + std::to_string(::getpid()) + "." + target.filename().string());
}

std::string free_space_note(const std::filesystem::path& file) {
  std::error_code ec;
  const auto dir = file.has_parent_path() ? file.parent_path() : std::filesystem::path(".");
  const auto s = std::filesystem::space(dir, ec);
  if (ec) return {};
  char buf[96];
  std::snprintf(buf, sizeof buf, " (%.3g MB free on its file system)", static_cast<double>(s.available) * 1e-6);
  return buf;
}

std::size_t remove_stale_temporaries(const std::filesystem::path& dir, int depth) {
  const std::string own = ".tmp." + std::to_string(::getpid()) + ".";
  std::size_t removed = 0;
  std::error_code ec;
  for (auto it = std::filesystem::recursive_directory_iterator(dir, ec);
       !ec && it != std::filesystem::recursive_directory_iterator(); it.increment(ec)) {
    if (it.depth() >= depth) it.disable_recursion_pending();
    const std::string name = it->path().filename().string();
    // temporary_path_for's names only: ".tmp.<pid>.<target>"
    const auto dot = name.find('.', 5);
    const bool ours = name.rfind(".tmp.", 0) == 0 && dot != std::string::npos && dot > 5 &&
                      name.find_first_not_of("0123456789", 5) == dot;
    if (ours && name.rfind(own, 0) != 0 && it->is_regular_file()) {
      std::error_code rm;
      if (std::filesystem::remove(it->path(), rm)) ++removed;
    }
  }
  return removed;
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
      throw RunError("write failed for " + tmp.string() + free_space_note(tmp));
    }
  }
  commit_file(tmp, target);
}

}  // namespace granwave
