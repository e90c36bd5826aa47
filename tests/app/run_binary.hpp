#pragma once
// Runs the built `mhgame` binary as a user would and captures its exit code and output.
#include <sys/wait.h>
#include <unistd.h>
#include <cstdlib>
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
