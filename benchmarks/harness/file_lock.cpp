#include "benchmarks/harness/file_lock.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include "benchmarks/harness/usage_error.hpp"

namespace sb::bench {

FileLock::FileLock(const std::string& path, bool wait) : fd_(::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644)) {
  if (fd_ < 0) throw UsageError("cannot open lock file '" + path + "'");
  held_ = ::flock(fd_, LOCK_EX | (wait ? 0 : LOCK_NB)) == 0;
}

FileLock::~FileLock() { ::close(fd_); }  // closing releases the lock

void FileLock::describe(const std::string& text) const {
  if (!held_ || ::ftruncate(fd_, 0) != 0) return;
  [[maybe_unused]] const ssize_t n = ::pwrite(fd_, text.data(), text.size(), 0);
}

}  // namespace sb::bench
