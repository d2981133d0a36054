// One writer per output folder, and one preparation per cached packing: advisory locks on a
// file (flock), which the kernel releases when the process ends however it ends, so a lock
// left by a killed run never blocks the next one.
#pragma once

#include <filesystem>
#include <functional>
#include <string>

namespace granwave {

class FileLock {
 public:
  // The lock on `file` (created if absent, holding the holder's PID), or InputError naming
  // `what` (the folder or packing it guards), the file and the PID of the process that holds
  // it.
  static FileLock try_exclusive(const std::filesystem::path& file, const std::string& what);
  // Waits for the lock on `file`: `waiting(pid)` once if another process holds it, then
  // every `poll` seconds `keep_waiting()`; a false from it gives up (RunError).
  static FileLock wait_exclusive(const std::filesystem::path& file, const std::function<void(long)>& waiting,
                                 const std::function<bool()>& keep_waiting, double poll = 0.2);
  FileLock(FileLock&& o) noexcept
      : fd_(o.fd_), created_dir_(std::move(o.created_dir_)), unwinding_at_(o.unwinding_at_) {
    o.fd_ = -1;
    o.created_dir_.clear();
  }
  FileLock& operator=(FileLock&& o) noexcept;
  FileLock(const FileLock&) = delete;
  FileLock& operator=(const FileLock&) = delete;
  ~FileLock();

 private:
  explicit FileLock(int fd) : fd_(fd) {}
  friend FileLock lock_output_folder(const std::filesystem::path& dir);
  int fd_ = -1;
  // lock_output_folder's folder where it created it, and the exceptions in flight then: a
  // lock released by an exception (bad input found after the lock) removes the lock file and
  // the folder if nothing else was written there, so that bad input writes nothing.
  std::filesystem::path created_dir_;
  int unwinding_at_ = 0;
};

// The lock of an output folder (`dir`/.granwave.lock; the folder is created): one granwave
// command writes a folder at a time. InputError naming the folder and the holder otherwise.
// Once it holds the lock it removes the temporaries a killed writer left there.
FileLock lock_output_folder(const std::filesystem::path& dir);

}  // namespace granwave
