#pragma once
// Runs the built `mhgame` binary as a user would and captures its exit code and output.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace mhgame::testing {

struct RunResult {
  int code = -1;
  std::string out, err;
};

inline std::string readFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// A fresh temporary directory (removed by the caller or left for inspection under /tmp).
inline std::string makeTempDir(const std::string& tag) {
  std::string tmpl = "/tmp/mhgame-test-" + tag + "-XXXXXX";
  char* p = mkdtemp(tmpl.data());
  return p ? std::string(p) : std::string();
}

/// A temporary directory removed when it goes out of scope, unless the running test has
/// failed or MHGAME_KEEP_TEST_DIRS is set: a failed run's outputs stay under /tmp to inspect.
class ScopedTempDir {
 public:
  explicit ScopedTempDir(const std::string& tag) : path_(makeTempDir(tag)) {}
  ScopedTempDir(const ScopedTempDir&) = delete;
  ScopedTempDir& operator=(const ScopedTempDir&) = delete;
  ~ScopedTempDir() {
    if (path_.empty() || ::testing::Test::HasFailure() || std::getenv("MHGAME_KEEP_TEST_DIRS"))
      return;
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

/// `args` is appended to the binary path as shell words (quote them yourself where needed).
inline RunResult runMhgame(const std::string& args) {
  const std::string dir = makeTempDir("run");
  const std::string cmd =
      std::string(MHGAME_BINARY) + " " + args + " >" + dir + "/out 2>" + dir + "/err </dev/null";
  const int status = std::system(cmd.c_str());
  RunResult r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  r.out = readFile(dir + "/out");
  r.err = readFile(dir + "/err");
  std::system(("rm -rf " + dir).c_str());
  return r;
}

}  // namespace mhgame::testing
