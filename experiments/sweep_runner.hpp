#pragma once
// Local execution of a sweep: N worker processes (fork/exec, each in its own process group, its
// own output folder `DIR/runs/NAME/` and log `run.log`), a per-run timeout, a progress bar on a
// terminal or plain log lines otherwise, and one SQLite transaction per finished run. A crash or
// timeout is recorded with its end reason and the tail of its log; the sweep goes on.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <ostream>
#include <string>
#include <vector>

#include "experiments/results_db.hpp"
#include "experiments/sweep_config.hpp"

namespace mhgame::sim {

struct LocalRunOptions {
  std::string out_dir;        ///< runs/ and (unless db_path is set) results.sqlite go here
  std::string db_path;        ///< empty: OUT/results.sqlite
  int jobs = 0;               ///< 0: the sweep's `jobs`
  bool resume = false;        ///< skip runs already stored with the same config hash
  bool retry_failed = false;  ///< with resume: run failed and timed-out runs again
  int shard_index = 0;        ///< run only runs with index % shard_count == shard_index
  int shard_count = 1;
  double kill_grace_s = 2;  ///< SIGTERM, then SIGKILL after this long (timeouts, Ctrl-C)
  std::string self_exe;     ///< the mhgame binary (default: /proc/self/exe)
  int progress = -1;        ///< 1 bar, 0 plain lines, -1: a bar if stderr is a terminal
};

struct SweepOutcome {
  std::size_t total = 0;    ///< runs of this sweep (or shard)
  std::size_t skipped = 0;  ///< already finished (resume)
  std::size_t ran = 0;
  std::size_t ok = 0, failed = 0, timed_out = 0;
  double wall_s = 0;
  bool interrupted = false;  ///< SIGINT/SIGTERM: workers stopped, finished runs kept
};

/// Makes the output folder (and runs/), checks it is writable: a clear error otherwise.
void prepareOutputDir(const std::string& out_dir);

/// Runs the sweep locally. Throws ResultsDbError / std::runtime_error on orchestration faults
/// (database unusable, disk full, output folder read-only); a failing run is not an error.
SweepOutcome runLocal(const SweepSpec& spec, const LocalRunOptions& opts, std::ostream& log);

/// Builds the record of one finished run from its folder (summary.json, run.log).
/// `wait_status` is waitpid's status; `timed_out` if the orchestrator stopped it.
RunRecord recordFromRun(const SweepSpec& spec, const RunSpec& run, const std::string& run_dir,
                        const std::string& run_dir_rel, int wait_status, bool timed_out,
                        double wall_s);

/// The last `max_lines` lines (at most `max_bytes`) of a file.
std::string fileTail(const std::string& path, std::size_t max_lines = 40,
                     std::size_t max_bytes = 4096);

}  // namespace mhgame::sim
