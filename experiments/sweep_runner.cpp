// Local sweep execution: process pool with fork/exec, timeouts, signals via sigtimedwait (no
// handlers, no global state), result records from summary.json, progress display.
#include "experiments/sweep_runner.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "experiments/folder_lock.hpp"

namespace mhgame::sim {
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

std::string signalName(int sig) {
  switch (sig) {
    case SIGABRT:
      return "SIGABRT";
    case SIGSEGV:
      return "SIGSEGV";
    case SIGKILL:
      return "SIGKILL";
    case SIGTERM:
      return "SIGTERM";
    case SIGBUS:
      return "SIGBUS";
    case SIGFPE:
      return "SIGFPE";
    case SIGILL:
      return "SIGILL";
    case SIGINT:
      return "SIGINT";
    case SIGHUP:
      return "SIGHUP";
    case SIGPIPE:
      return "SIGPIPE";
    case SIGXFSZ:
      return "SIGXFSZ";
    case SIGXCPU:
      return "SIGXCPU";
    default:
      return "signal_" + std::to_string(sig);
  }
}

std::string utcNow() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

std::string formatDuration(double s) {
  if (!std::isfinite(s) || s < 0) return "?";
  const long t = std::lround(s);
  char buf[32];
  if (t >= 3600) {
    std::snprintf(buf, sizeof buf, "%ldh%02ldm", t / 3600, (t / 60) % 60);
  } else if (t >= 60) {
    std::snprintf(buf, sizeof buf, "%ldm%02lds", t / 60, t % 60);
  } else {
    std::snprintf(buf, sizeof buf, "%lds", t);
  }
  return buf;
}

void flattenMetrics(const nlohmann::json& j, const std::string& prefix,
                    std::vector<std::pair<std::string, std::optional<double>>>& out) {
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string name = prefix.empty() ? it.key() : prefix + "_" + it.key();
    const auto& v = it.value();
    if (v.is_number()) {
      out.emplace_back(name, v.get<double>());
    } else if (v.is_boolean()) {
      out.emplace_back(name, v.get<bool>() ? 1.0 : 0.0);
    } else if (v.is_null()) {
      out.emplace_back(name, std::nullopt);
    } else if (v.is_object()) {
      flattenMetrics(v, name, out);
    }
  }
}

// Finds a program the way execvp would; empty if not found or not executable.
std::string findProgram(const std::string& prog) {
  if (prog.find('/') != std::string::npos)
    return access(prog.c_str(), X_OK) == 0 ? prog : std::string();
  const char* path = std::getenv("PATH");
  std::stringstream ss(path ? path : "/usr/bin:/bin");
  std::string dir;
  while (std::getline(ss, dir, ':')) {
    const std::string p = (dir.empty() ? "." : dir) + "/" + prog;
    if (access(p.c_str(), X_OK) == 0) return p;
  }
  return "";
}

// The progress display: a bar redrawn in place on a terminal, one line per run otherwise.
class Progress {
 public:
  Progress(std::ostream& out, bool bar, std::string name, std::size_t total, std::size_t skipped)
      : out_(out),
        bar_(bar),
        name_(std::move(name)),
        total_(total),
        done_(skipped),
        skipped_(skipped),
        start_(Clock::now()) {}

  void finished(const RunSpec& run, const RunRecord& r, const std::string& log_path,
                std::size_t running) {
    ++done_;
    if (r.status != "ok") ++failed_;
    std::ostringstream line;
    line << "[" << done_ << "/" << total_ << "] " << (r.status == "ok" ? "ok     " : "FAILED ")
         << run.run_key << " -> " << r.end_reason;
    char wall[32];
    std::snprintf(wall, sizeof wall, " (%.1f s)", r.wall_time_s);
    line << wall;
    if (r.status != "ok") line << "  log: " << log_path;
    if (bar_) {
      if (r.status != "ok") out_ << "\r\033[K" << line.str() << "\n";
      draw(running);
    } else {
      out_ << "sweep " << name_ << ": " << line.str() << "\n" << std::flush;
    }
  }
  void draw(std::size_t running) {
    if (!bar_) return;
    const std::size_t width = 30;
    const std::size_t filled = total_ ? width * done_ / total_ : width;
    out_ << "\r\033[K[" << std::string(filled, '#') << std::string(width - filled, '-') << "] "
         << done_ << "/" << total_ << "  failed " << failed_ << "  " << rateText() << "  ETA "
         << etaText() << "  (" << running << " running)" << std::flush;
  }
  void end() {
    if (bar_) out_ << "\n";
    out_ << "sweep " << name_ << ": " << done_ << "/" << total_ << " done, " << failed_
         << " failed, " << skipped_ << " skipped (already finished), " << rateText() << ", "
         << formatDuration(elapsed()) << "\n"
         << std::flush;
  }

 private:
  double elapsed() const { return std::chrono::duration<double>(Clock::now() - start_).count(); }
  double rate() const {  // runs per second, of this invocation
    const double e = elapsed();
    return e > 0 ? static_cast<double>(done_ - skipped_) / e : 0;
  }
  std::string rateText() const {
    char buf[48];
    std::snprintf(buf, sizeof buf, "%.1f runs/min", rate() * 60);
    return buf;
  }
  std::string etaText() const {
    const double r = rate();
    if (r <= 0) return "?";
    return formatDuration(static_cast<double>(total_ - done_) / r);
  }

  std::ostream& out_;
  bool bar_;
  std::string name_;
  std::size_t total_, done_, skipped_, failed_ = 0;
  Clock::time_point start_;
};

// Blocks the signals the orchestrator waits for; restores the mask (draining what is pending).
class SignalBlock {
 public:
  SignalBlock() {
    sigemptyset(&set_);
    sigaddset(&set_, SIGCHLD);
    sigaddset(&set_, SIGINT);
    sigaddset(&set_, SIGTERM);
    sigaddset(&set_, SIGHUP);
    pthread_sigmask(SIG_BLOCK, &set_, &old_);
  }
  ~SignalBlock() {
    // Drain a pending SIGCHLD (ours); leave an interrupting signal to act after restore.
    sigset_t chld;
    sigemptyset(&chld);
    sigaddset(&chld, SIGCHLD);
    const timespec zero{0, 0};
    while (sigtimedwait(&chld, nullptr, &zero) > 0) {
    }
    pthread_sigmask(SIG_SETMASK, &old_, nullptr);
  }
  SignalBlock(const SignalBlock&) = delete;
  SignalBlock& operator=(const SignalBlock&) = delete;
  const sigset_t& set() const { return set_; }
  const sigset_t& old() const { return old_; }

 private:
  sigset_t set_, old_;
};

struct Active {
  pid_t pid = -1;
  const RunSpec* run = nullptr;
  std::string dir, log_path;
  Clock::time_point start, deadline;
  std::optional<Clock::time_point> kill_at;
  bool timed_out = false;
};

pid_t launch(const std::vector<std::string>& args, const std::string& log_path,
             const sigset_t& child_mask) {
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  const int log_fd = open(log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (log_fd < 0)
    throw std::runtime_error("cannot create the run log " + log_path + ": " + std::strerror(errno));
  const int null_fd = open("/dev/null", O_RDONLY | O_CLOEXEC);
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid < 0) {
    const int e = errno;
    close(log_fd);
    if (null_fd >= 0) close(null_fd);
    throw std::runtime_error(std::string("fork failed: ") + std::strerror(e));
  }
  if (pid == 0) {
    // Child: only async-signal-safe calls until exec.
    setpgid(0, 0);
    // A killed orchestrator takes its workers along (no orphan writes into a resumed sweep).
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (getppid() != parent) _exit(126);
    if (null_fd >= 0) dup2(null_fd, 0);
    dup2(log_fd, 1);
    dup2(log_fd, 2);
    signal(SIGPIPE, SIG_DFL);
    sigprocmask(SIG_SETMASK, &child_mask, nullptr);
    execvp(argv[0], argv.data());
    const char msg[] = "mhgame sweep: cannot execute the worker: ";
    (void)!write(2, msg, sizeof msg - 1);
    const char* err = std::strerror(errno);
    (void)!write(2, err, std::strlen(err));
    (void)!write(2, "\n", 1);
    _exit(127);
  }
  setpgid(pid, pid);  // also from the parent: no race with kill(-pid)
  close(log_fd);
  if (null_fd >= 0) close(null_fd);
  return pid;
}

}  // namespace

std::string fileTail(const std::string& path, std::size_t max_lines, std::size_t max_bytes) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return "";
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  const std::streamoff from =
      std::max<std::streamoff>(0, size - static_cast<std::streamoff>(max_bytes));
  in.seekg(from);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::size_t lines = 0;
  std::size_t pos = text.size();
  if (pos && text[pos - 1] == '\n') --pos;
  while (pos > 0) {
    const std::size_t nl = text.rfind('\n', pos - 1);
    if (nl == std::string::npos) break;
    if (++lines >= max_lines) {
      text = text.substr(nl + 1);
      break;
    }
    pos = nl;
  }
  return text;
}

void prepareOutputDir(const std::string& out_dir) {
  std::error_code ec;
  fs::create_directories(fs::path(out_dir) / "runs", ec);
  if (ec)
    throw std::runtime_error("cannot create the output folder " + out_dir + ": " + ec.message());
  const std::string probe = (fs::path(out_dir) / ".mhgame-write-test").string();
  const int fd = open(probe.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0)
    throw std::runtime_error("the output folder " + out_dir +
                             " is not writable: " + std::strerror(errno));
  const char buf[4096] = {};
  const ssize_t n = write(fd, buf, sizeof buf);
  const int e = errno;
  const bool synced = n == static_cast<ssize_t>(sizeof buf) && fsync(fd) == 0;
  close(fd);
  unlink(probe.c_str());
  if (!synced) {
    throw std::runtime_error("cannot write to the output folder " + out_dir + ": " +
                             (n < 0 || e == ENOSPC ? std::strerror(e) : "short write") +
                             (e == ENOSPC ? " (the disk is full)" : ""));
  }
}

RunRecord recordFromRun(const SweepSpec& spec, const RunSpec& run, const std::string& run_dir,
                        const std::string& run_dir_rel, int wait_status, bool timed_out,
                        double wall_s) {
  RunRecord r;
  r.sweep_id = spec.name;
  r.run_key = run.run_key;
  r.run_index = static_cast<std::int64_t>(run.index);
  r.config_hash = run.config_hash;
  r.seed = run.seed;
  r.variant = run.variant;
  r.params = run.params;
  r.run_dir = run_dir_rel;
  r.wall_time_s = wall_s;
  r.finished_at = utcNow();

  nlohmann::json summary;
  bool have_summary = false;
  {
    std::ifstream in(fs::path(run_dir) / "summary.json");
    if (in) {
      summary = nlohmann::json::parse(in, nullptr, false);
      have_summary = summary.is_object();
    }
  }
  std::string summary_reason;
  if (have_summary) {
    if (summary.contains("end_reason") && summary["end_reason"].is_string())
      summary_reason = summary["end_reason"].get<std::string>();
    if (summary.contains("metrics") && summary["metrics"].is_object())
      flattenMetrics(summary["metrics"], "", r.metrics);
    if (summary.contains("config") && !summary["config"].is_null())
      r.config_json = summary["config"].dump();
    if (summary.contains("versions") && summary["versions"].is_object()) {
      const auto& v = summary["versions"];
      r.versions_json = v.dump();
      if (v.contains("mhgame") && v["mhgame"].is_string()) r.mhgame_version = v["mhgame"];
      if (v.contains("sumo") && v["sumo"].is_string()) r.sumo_version = v["sumo"];
    }
  }
  if (timed_out) {
    r.status = "timeout";
    r.end_reason = "timeout";
  } else if (WIFSIGNALED(wait_status)) {
    r.status = "failed";
    r.end_reason = "crash_" + signalName(WTERMSIG(wait_status));
  } else if (WIFEXITED(wait_status)) {
    const int code = WEXITSTATUS(wait_status);
    r.exit_code = code;
    if (code == 0 && have_summary) {
      r.status = "ok";
      r.end_reason = summary_reason.empty() ? "completed" : summary_reason;
    } else if (code == 0) {
      r.status = "failed";
      r.end_reason = "no_summary";
    } else {
      r.status = "failed";
      r.end_reason = !summary_reason.empty() ? summary_reason
                     : code == 2             ? "config_error"
                     : code == 127           ? "exec_failed"
                                             : "exit_" + std::to_string(code);
    }
  } else {
    r.status = "failed";
    r.end_reason = "unknown";
  }
  if (r.status != "ok") r.log_tail = fileTail((fs::path(run_dir) / "run.log").string());
  return r;
}

namespace {

void checkOutputAndShard(const LocalRunOptions& opts) {
  if (opts.out_dir.empty()) throw std::runtime_error("no output folder given (--out)");
  if (opts.shard_count < 1 || opts.shard_index < 0 || opts.shard_index >= opts.shard_count)
    throw std::runtime_error("bad shard " + std::to_string(opts.shard_index) + "/" +
                             std::to_string(opts.shard_count));
}

// The worker must exist before anything starts.
void checkWorker(const SweepSpec& spec, const std::string& self) {
  RunSpec probe;
  const auto argv = workerArgv(spec, probe, "", self);
  if (findProgram(argv[0]).empty())
    throw config::ConfigError(spec.file, "command",
                              "the worker '" + argv[0] + "' is not an executable program");
}

// The database path (OUT/results.sqlite unless given; its folder is made if given).
std::string localDbPath(const LocalRunOptions& opts) {
  if (opts.db_path.empty()) return (fs::path(opts.out_dir) / "results.sqlite").string();
  std::error_code ec;
  const fs::path parent = fs::absolute(opts.db_path).parent_path();
  fs::create_directories(parent, ec);
  if (ec) throw std::runtime_error("cannot create " + parent.string() + ": " + ec.message());
  return opts.db_path;
}

void recordSweepFile(ResultsDb& db, const SweepSpec& spec) {
  std::ifstream in(spec.file);
  std::stringstream ss;
  ss << in.rdbuf();
  db.recordSweep(spec.name, spec.file, ss.str());
}

// The runs of this shard still to do; counts the shard's runs and the finished ones skipped.
std::vector<const RunSpec*> runsToDo(const std::vector<RunSpec>& all,
                                     const std::map<std::string, ResultsDb::StoredRun>& stored,
                                     const LocalRunOptions& opts, SweepOutcome& outcome) {
  std::vector<const RunSpec*> todo;
  for (const auto& r : all) {
    if (static_cast<int>(r.index % static_cast<std::size_t>(opts.shard_count)) != opts.shard_index)
      continue;
    ++outcome.total;
    const auto it = stored.find(r.run_key);
    const bool done = it != stored.end() && it->second.config_hash == r.config_hash &&
                      (it->second.status == "ok" || !opts.retry_failed);
    if (opts.resume && done) {
      ++outcome.skipped;
      continue;
    }
    todo.push_back(&r);
  }
  return todo;
}

// Stored runs of this sweep id that the sweep file no longer has are kept, with a note.
void noteStaleRuns(const std::vector<RunSpec>& all,
                   const std::map<std::string, ResultsDb::StoredRun>& stored, const SweepSpec& spec,
                   const LocalRunOptions& opts, const std::string& db_path, std::ostream& log) {
  std::set<std::string> current;
  for (const auto& r : all) current.insert(r.run_key);
  std::size_t stale = 0;
  for (const auto& [key, s] : stored) stale += current.count(key) ? 0 : 1;
  if (stale > 0 && opts.shard_count == 1)
    log << "sweep " << spec.name << ": note: " << db_path << " holds " << stale
        << " run(s) of this sweep id that the sweep file no longer has (kept)\n";
}

Clock::duration toDuration(double s) {
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
}

// The worker processes of a local sweep: starts runs up to `jobs`, waits for a child, a signal
// or a deadline, stops timed-out or interrupted workers, and records every finished run.
class WorkerPool {
 public:
  WorkerPool(const SweepSpec& spec, const LocalRunOptions& opts, std::string self, int jobs,
             bool bar, const SignalBlock& signals, ResultsDb& db, Progress& progress,
             SweepOutcome& outcome, std::ostream& log)
      : spec_(spec),
        opts_(opts),
        self_(std::move(self)),
        jobs_(jobs),
        bar_(bar),
        grace_(toDuration(opts.kill_grace_s)),
        timeout_(toDuration(spec.timeout_s)),
        signals_(signals),
        db_(db),
        progress_(progress),
        outcome_(outcome),
        log_(log) {}

  // Runs every run of `todo` (until interrupted). On an orchestration fault every worker is
  // killed and reaped before the exception goes on.
  void run(const std::vector<const RunSpec*>& todo);

 private:
  void start(const RunSpec& run);

  // Sleeps until a child exits, a signal arrives, a deadline passes or (bar) 1 s. SIGINT,
  // SIGTERM and SIGHUP stop the sweep: every worker gets SIGTERM, SIGKILL after the grace.
  void waitForEvent();

  void stopAll(int sig) {
    for (auto& a : active_) {
      kill(-a.pid, sig);
      if (!a.kill_at) a.kill_at = Clock::now() + grace_;
    }
  }

  // A run past its timeout gets SIGTERM, then SIGKILL after the grace.
  void enforceDeadlines();

  void reapFinished();

  void record(const Active& a, int status);

  void abortAll() {
    for (auto& a : active_) kill(-a.pid, SIGKILL);
    for (auto& a : active_) waitpid(a.pid, nullptr, 0);
    active_.clear();
  }

  const SweepSpec& spec_;
  const LocalRunOptions& opts_;
  const std::string self_;
  const int jobs_;
  const bool bar_;
  const Clock::duration grace_, timeout_;
  const SignalBlock& signals_;
  ResultsDb& db_;
  Progress& progress_;
  SweepOutcome& outcome_;
  std::ostream& log_;
  std::vector<Active> active_;
  bool stop_ = false;
};

void WorkerPool::run(const std::vector<const RunSpec*>& todo) {
  try {
    std::size_t next = 0;
    while (true) {
      while (!stop_ && static_cast<int>(active_.size()) < jobs_ && next < todo.size())
        start(*todo[next++]);
      if (active_.empty()) break;
      progress_.draw(active_.size());
      waitForEvent();
      enforceDeadlines();
      reapFinished();
    }
  } catch (...) {
    abortAll();
    throw;
  }
}

void WorkerPool::start(const RunSpec& run) {
  Active a;
  a.run = &run;
  a.dir = (fs::path(opts_.out_dir) / "runs" / run.dir_name).string();
  std::error_code ec;
  fs::remove_all(a.dir, ec);  // a stale attempt (killed sweep) must not leak in
  fs::create_directories(a.dir, ec);
  if (ec) throw std::runtime_error("cannot create the run folder " + a.dir + ": " + ec.message());
  a.log_path = (fs::path(a.dir) / "run.log").string();
  a.start = Clock::now();
  a.deadline = a.start + timeout_;
  a.pid = launch(workerArgv(spec_, run, a.dir, self_), a.log_path, signals_.old());
  active_.push_back(std::move(a));
}

void WorkerPool::waitForEvent() {
  auto wake = Clock::now() + std::chrono::seconds(1);
  for (const auto& a : active_) wake = std::min(wake, a.kill_at ? *a.kill_at : a.deadline);
  const double wait_s = std::max(0.0, std::chrono::duration<double>(wake - Clock::now()).count());
  timespec ts;
  ts.tv_sec = static_cast<time_t>(wait_s);
  ts.tv_nsec = static_cast<long>((wait_s - static_cast<double>(ts.tv_sec)) * 1e9);
  const int sig = sigtimedwait(&signals_.set(), nullptr, &ts);
  if (sig == SIGINT || sig == SIGTERM || sig == SIGHUP) {
    if (!stop_) {
      log_ << (bar_ ? "\n" : "") << "sweep " << spec_.name << ": interrupted (" << signalName(sig)
           << "); stopping " << active_.size() << " running worker(s)\n"
           << std::flush;
    }
    stop_ = true;
    outcome_.interrupted = true;
    stopAll(SIGTERM);
  }
}

void WorkerPool::enforceDeadlines() {
  const auto now = Clock::now();
  for (auto& a : active_) {
    if (a.kill_at && now >= *a.kill_at) {
      kill(-a.pid, SIGKILL);
    } else if (!a.timed_out && !stop_ && now >= a.deadline) {
      a.timed_out = true;
      kill(-a.pid, SIGTERM);
      a.kill_at = now + grace_;
    }
  }
}

void WorkerPool::reapFinished() {
  for (std::size_t i = 0; i < active_.size();) {
    int status = 0;
    const pid_t r = waitpid(active_[i].pid, &status, WNOHANG);
    if (r == 0) {
      ++i;
      continue;
    }
    Active a = std::move(active_[i]);
    active_.erase(active_.begin() + static_cast<std::ptrdiff_t>(i));
    kill(-a.pid, SIGKILL);                // leftovers of the worker's process group
    if (stop_ && !a.timed_out) continue;  // interrupted: not finished, runs again on resume
    record(a, r < 0 ? 0 : status);
  }
}

void WorkerPool::record(const Active& a, int status) {
  const double wall = std::chrono::duration<double>(Clock::now() - a.start).count();
  RunRecord rec =
      recordFromRun(spec_, *a.run, a.dir, "runs/" + a.run->dir_name, status, a.timed_out, wall);
  db_.upsert(rec);
  ++outcome_.ran;
  if (rec.status == "ok") {
    ++outcome_.ok;
  } else if (rec.status == "timeout") {
    ++outcome_.timed_out;
  } else {
    ++outcome_.failed;
  }
  progress_.finished(*a.run, rec, a.log_path, active_.size());
}

}  // namespace

SweepOutcome runLocal(const SweepSpec& spec, const LocalRunOptions& opts, std::ostream& log) {
  checkOutputAndShard(opts);
  const std::string self = opts.self_exe.empty() ? selfExecutable() : opts.self_exe;
  checkWorker(spec, self);
  const std::vector<RunSpec> all = expandRuns(spec);
  prepareOutputDir(opts.out_dir);
  const std::string db_path = localDbPath(opts);
  const FolderLock lock(db_path);
  // Shards (Slurm) may live on a network file system: no WAL there.
  ResultsDb db(db_path, ResultsDb::Mode::kReadWrite,
               opts.shard_count > 1 || !opts.db_path.empty() ? ResultsDb::Journal::kRollback
                                                             : ResultsDb::Journal::kWal);
  recordSweepFile(db, spec);

  std::map<std::string, ResultsDb::StoredRun> stored;
  for (auto& s : db.finishedRuns(spec.name)) stored[s.run_key] = s;
  SweepOutcome outcome;
  const std::vector<const RunSpec*> todo = runsToDo(all, stored, opts, outcome);
  noteStaleRuns(all, stored, spec, opts, db_path, log);
  const int jobs = std::max(1, opts.jobs > 0 ? opts.jobs : spec.jobs);
  const bool bar = opts.progress >= 0 ? opts.progress == 1 : isatty(STDERR_FILENO) == 1;
  log << "sweep " << spec.name << ": " << outcome.total << " runs, " << outcome.skipped
      << " already finished, " << todo.size() << " to run with " << jobs << " worker"
      << (jobs > 1 ? "s" : "") << "; results in " << db_path << "\n"
      << std::flush;
  Progress progress(log, bar, spec.name, outcome.total, outcome.skipped);
  const auto t0 = Clock::now();
  SignalBlock signals;
  WorkerPool(spec, opts, self, jobs, bar, signals, db, progress, outcome, log).run(todo);
  outcome.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
  progress.end();
  return outcome;
}

}  // namespace mhgame::sim
