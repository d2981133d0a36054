#include "granwave/core/lock.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <exception>
#include <system_error>
#include <chrono>
#include <cstring>
#include <string>
#include <thread>

#include "granwave/core/atomic_file.hpp"
#include "granwave/core/errors.hpp"

namespace granwave {

namespace {
int open_lock_file(const std::filesystem::path& file) {
  const int fd = ::open(file.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) throw RunError("cannot open the lock file " + file.string() + ": " + std::strerror(errno));
  return fd;
}
// The PID the holder wrote into the file (0 if it has not yet, or it is unreadable).
long holder_pid(int fd) {
  char buf[32] = {};
  const ssize_t n = ::pread(fd, buf, sizeof buf - 1, 0);
  return n > 0 ? std::strtol(buf, nullptr, 10) : 0;
}
void write_pid(int fd) {
  const std::string pid = std::to_string(static_cast<long>(::getpid())) + "\n";
  if (::ftruncate(fd, 0) != 0 || ::pwrite(fd, pid.data(), pid.size(), 0) != static_cast<ssize_t>(pid.size())) {
    // The lock holds without the PID; only another process's message is poorer for it.
  }
}
// LOCK_EX | LOCK_NB: true when taken, false when another process holds it.
bool try_flock(int fd, const std::filesystem::path& file) {
  while (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    if (errno == EWOULDBLOCK) return false;
    if (errno != EINTR) throw RunError("cannot lock " + file.string() + ": " + std::strerror(errno));
  }
  return true;
}
}  // namespace

FileLock FileLock::try_exclusive(const std::filesystem::path& file, const std::string& what) {
  const int fd = open_lock_file(file);
  if (!try_flock(fd, file)) {
    const long pid = holder_pid(fd);
    ::close(fd);
    throw InputError({{what, "lock", file.string(),
                       "another granwave (pid " + (pid > 0 ? std::to_string(pid) : std::string("unknown")) +
                           ") is writing it; wait for it to finish, or give another output folder"}});
  }
  write_pid(fd);
  return FileLock(fd);
}

FileLock FileLock::wait_exclusive(const std::filesystem::path& file, const std::function<void(long)>& waiting,
                                  const std::function<bool()>& keep_waiting, double poll) {
  const int fd = open_lock_file(file);
  bool told = false;
  while (!try_flock(fd, file)) {
    if (!told) {
      waiting(holder_pid(fd));
      told = true;
    }
    if (!keep_waiting()) {
      ::close(fd);
      throw RunError("stopped while waiting for the lock " + file.string());
    }
    std::this_thread::sleep_for(std::chrono::duration<double>(poll));
  }
  write_pid(fd);
  return FileLock(fd);
}

FileLock& FileLock::operator=(FileLock&& o) noexcept {
  if (this != &o) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = o.fd_;
    created_dir_ = std::move(o.created_dir_);
    unwinding_at_ = o.unwinding_at_;
    o.fd_ = -1;
    o.created_dir_.clear();
  }
  return *this;
}

FileLock::~FileLock() {
  if (!created_dir_.empty() && std::uncaught_exceptions() > unwinding_at_) {
    std::error_code ec;  // (the lock is still held: no other process can have taken the folder)
    std::filesystem::remove(created_dir_ / ".granwave.lock", ec);
    std::filesystem::remove(created_dir_, ec);  // only if empty
  }
  if (fd_ >= 0) ::close(fd_);  // closing the descriptor releases the lock
}

FileLock lock_output_folder(const std::filesystem::path& dir) {
  const bool existed = std::filesystem::exists(dir);
  std::filesystem::create_directories(dir);
  FileLock lock = FileLock::try_exclusive(dir / ".granwave.lock", dir.string());
  remove_stale_temporaries(dir);  // a killed writer's: this process now owns the folder
  if (!existed) {
    lock.created_dir_ = dir;
    lock.unwinding_at_ = std::uncaught_exceptions();
  }
  return lock;
}

}  // namespace granwave
