// Results are written to a temporary name beside the target and renamed when complete, so
// that a failed or interrupted run never leaves a file that looks complete but is not.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

namespace granwave {

// Temporary name for `target` in the same directory (rename is atomic there).
std::filesystem::path temporary_path_for(const std::filesystem::path& target);
// Renames tmp onto target; throws RunError with both names on failure.
void commit_file(const std::filesystem::path& tmp, const std::filesystem::path& target);
// Writes text to target through a temporary file.
void write_file_atomic(const std::filesystem::path& target, std::string_view text);
// " (N MB free on its file system)" for the folder of `file`: for the message of a write that
// failed (a full disk).
std::string free_space_note(const std::filesystem::path& file);
// Removes the temporaries other processes left in `dir` and its subfolders (to `depth`
// levels): for a caller that holds the folder's lock (lock.hpp), every temporary not its own
// is a dead process's. Returns how many it removed.
std::size_t remove_stale_temporaries(const std::filesystem::path& dir, int depth = 3);

}  // namespace granwave
