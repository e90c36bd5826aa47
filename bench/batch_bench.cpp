// Sweep orchestration benchmarks with the fake worker (tests/experiments/fake_worker.sh):
//  - BM_SweepThroughput/jobs: runs per minute of CPU-bound runs (each spins ~0.25 s) with
//    --jobs 1 and 2 (on 2 cores the ratio should be near 2);
//  - BM_OrchestrationOverhead: the wall time per run of a sweep of instant runs minus the time
//    to fork/exec/wait the same worker directly: what the orchestrator adds (database commit,
//    summary parsing, run folder, process group) per run.
#include <benchmark/benchmark.h>
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <ostream>

#include "common/version.hpp"
#include "experiments/sweep_config.hpp"
#include "experiments/sweep_runner.hpp"

extern char** environ;

namespace mhgame::sim {
namespace {
namespace fs = std::filesystem;

// The source tree (not __FILE__, which the compiler cache makes relative to the build folder).
const fs::path kRoot = fs::path(sourceDir());
const std::string kWorker = (kRoot / "tests/experiments/fake_worker.sh").string();
const std::string kBase = (kRoot / "tests/experiments/data/sweep_base.yaml").string();

std::string tempDir() {
  std::string tmpl = "/tmp/mhgame-bench-XXXXXX";
  return mkdtemp(tmpl.data());
}

SweepSpec spec(int seeds, const std::vector<std::string>& worker_opts, const std::string& dir) {
  std::string text = "name: bench\nbase: " + kBase +
                     "\ngrid: {hypotheses.lane_change_prior: [0.1, 0.9]}\n"
                     "seeds: {first: 1, count: " +
                     std::to_string(seeds) + "}\nvariants: [game, ignore]\ncommand: [" + kWorker;
  for (const auto& o : worker_opts) text += ", \"" + o + "\"";
  text += "]\n";
  const std::string path = dir + "/sweep.yaml";
  std::ofstream(path) << text;
  return loadSweep(path);
}

void BM_SweepThroughput(benchmark::State& state) {
  const int jobs = static_cast<int>(state.range(0));
  double runs = 0, seconds = 0;
  for (auto _ : state) {
    const std::string dir = tempDir();
    const SweepSpec s = spec(2, {"--spin", "0.25"}, dir);  // 8 runs
    LocalRunOptions o;
    o.out_dir = dir + "/out";
    o.jobs = jobs;
    o.progress = 0;
    std::ostream null(nullptr);
    const SweepOutcome out = runLocal(s, o, null);
    runs += static_cast<double>(out.ran);
    seconds += out.wall_s;
    fs::remove_all(dir);
  }
  state.counters["runs_per_min"] = runs / seconds * 60;
}
BENCHMARK(BM_SweepThroughput)
    ->ArgName("jobs")
    ->Arg(1)
    ->Arg(2)
    ->Iterations(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

double directRunSeconds(const std::string& dir, int n) {
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < n; ++i) {
    const std::string out = dir + "/direct" + std::to_string(i);
    std::vector<std::string> args{
        kWorker, "run", kBase, "--seed", "1", "--set", "planner.variant=game", "--out", out};
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
    pid_t pid = 0;
    posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&fa);
    waitpid(pid, nullptr, 0);
  }
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / n;
}

void BM_OrchestrationOverhead(benchmark::State& state) {
  double per_run = 0, direct = 0;
  int iters = 0;
  for (auto _ : state) {
    const std::string dir = tempDir();
    const SweepSpec s = spec(10, {}, dir);  // 40 instant runs
    LocalRunOptions o;
    o.out_dir = dir + "/out";
    o.jobs = 1;
    o.progress = 0;
    std::ostream null(nullptr);
    const SweepOutcome out = runLocal(s, o, null);
    per_run += out.wall_s / static_cast<double>(out.ran);
    direct += directRunSeconds(dir, 40);
    ++iters;
    fs::remove_all(dir);
  }
  state.counters["sweep_ms_per_run"] = per_run / iters * 1e3;
  state.counters["worker_alone_ms"] = direct / iters * 1e3;
  state.counters["overhead_ms_per_run"] = (per_run - direct) / iters * 1e3;
}
BENCHMARK(BM_OrchestrationOverhead)->Iterations(3)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace mhgame::sim
