// An exclusive flock(2) on a file, held for the object's lifetime. Used where several processes
// (matrix cells, cluster tasks) share one run tree or data/ directory.
#pragma once

#include <string>

namespace sb::bench {

class FileLock {
 public:
  // Blocks until the lock is ours (wait = true) or gives up at once (check held()).
  FileLock(const std::string& path, bool wait);
  ~FileLock();
  FileLock(const FileLock&) = delete;
  FileLock& operator=(const FileLock&) = delete;
  bool held() const { return held_; }
  // Replaces the lock file's content (who holds it), for people looking at the tree.
  void describe(const std::string& text) const;

 private:
  int fd_ = -1;
  bool held_ = false;
};

}  // namespace sb::bench
