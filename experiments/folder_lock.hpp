#pragma once
// One writer per results database: a sweep (or a Slurm merge) holds an exclusive lock on
// DB.lock for as long as it writes DB and the run folders beside it. A second sweep on the same
// folder fails at once, naming the holder's pid, instead of interleaving its runs and schema
// changes with the first's. The lock is an flock(2) on an open file, so the kernel drops it when
// the holder exits, killed or not: a stale lock file is harmless.
#include <string>

namespace mhgame::sim {

class FolderLock {
 public:
  /// Takes the lock on `db_path` + ".lock"; throws config::ConfigError (exit 2) naming the
  /// holder's pid if another process holds it, std::runtime_error if the file cannot be made.
  explicit FolderLock(const std::string& db_path);
  ~FolderLock();
  FolderLock(const FolderLock&) = delete;
  FolderLock& operator=(const FolderLock&) = delete;
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  int fd_ = -1;
};

}  // namespace mhgame::sim
