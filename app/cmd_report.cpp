// `mhgame report DIR/results.sqlite`: statistics per parameter value and variant (markdown,
// CSV) and plots (matplotlib through /usr/bin/python3, the Debian interpreter).
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>

#include "app/cli.hpp"
#include "app/command.hpp"
#include "experiments/report_runs.hpp"
#include "experiments/report_stats.hpp"
#include "experiments/results_db.hpp"

namespace mhgame::app {

namespace {
namespace fs = std::filesystem;

struct ReportArgs {
  std::string db;
  std::string by;
  std::string out;
  std::string sweep;
  std::string baseline;
  std::uint64_t seed = 20240613;
  int resamples = 2000;
  bool no_plots = false;
  std::string python;
};

void writeFile(const fs::path& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  out.close();
  if (!out) throw std::runtime_error("cannot write " + path.string());
}

int runReport(const ReportArgs& a) {
  sim::ResultsDb db(a.db, sim::ResultsDb::Mode::kReadOnly);
  const auto runs = db.readRuns(a.sweep);
  if (runs.empty())
    throw std::runtime_error(a.db + " holds no runs" +
                             (a.sweep.empty() ? "" : " of sweep " + a.sweep));
  sim::ReportOptions ro;
  ro.by = a.by;
  ro.seed = a.seed;
  ro.resamples = a.resamples;
  ro.baseline = a.baseline;
  const sim::Report rep = sim::buildReport(runs, ro);

  const fs::path out =
      a.out.empty() ? fs::absolute(a.db).parent_path() / "report" : fs::path(a.out);
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec) throw std::runtime_error("cannot create " + out.string() + ": " + ec.message());
  writeFile(out / "summary.csv", sim::reportCsv(rep));
  writeFile(out / "paired.csv", sim::pairedCsv(rep));
  writeFile(out / "runs.csv", sim::runsCsv(runs, rep.by));

  std::vector<std::string> figures;
  if (!a.no_plots) {
    const char* env = std::getenv("MHGAME_PYTHON");
    const std::string python = !a.python.empty() ? a.python : env ? env : "/usr/bin/python3";
    const sim::PlotResult plots = sim::makePlots(python, sim::plotScriptPath(), out.string(),
                                                 rep.by.empty() ? "parameter" : rep.by);
    figures = plots.figures;
    if (!plots.error.empty())
      std::cerr << "mhgame report: warning: " << plots.error << "; markdown and CSV are written\n";
  }
  const std::string runs_section =
      sim::runsToLookAtMarkdown(sim::runsToLookAt(runs, rep.by), rep.by,
                                fs::absolute(a.db).parent_path().string(), out.string());
  writeFile(out / "report.md", sim::reportMarkdown(rep, a.db, figures, runs_section));
  std::cout << "report: " << rep.groups.size() << " groups from " << rep.total_runs << " runs -> "
            << (out / "report.md").string() << "\n";
  return kExitOk;
}

}  // namespace

void addReportCommand(CLI::App& app, CommonOptions&, Action& action) {
  auto args = std::make_shared<ReportArgs>();
  CLI::App* cmd =
      app.add_subcommand("report",
                         "Statistics of a sweep's results: per parameter value and variant, paired "
                         "comparisons between variants on the same seeds, plots");
  cmd->add_option("DB", args->db, "The results database (DIR/results.sqlite)")->required();
  cmd->add_option("--by", args->by, "Parameter key to group by (default: the first one)");
  cmd->add_option("--out", args->out, "Output folder (default DIR/report)");
  cmd->add_option("--sweep", args->sweep, "Only this sweep id (default: every sweep in the file)");
  cmd->add_option("--baseline", args->baseline,
                  "Variant the others are compared with (default game, or the first)");
  cmd->add_option("--seed", args->seed, "Seed of the bootstrap resampling");
  cmd->add_option("--resamples", args->resamples, "Bootstrap resamples")
      ->check(CLI::Range(100, 1000000));
  cmd->add_flag("--no-plots", args->no_plots, "Write markdown and CSV only");
  cmd->add_option("--python", args->python,
                  "Python with matplotlib (default $MHGAME_PYTHON or /usr/bin/python3)");
  cmd->callback([args, &action]() { action = [args]() { return runReport(*args); }; });
}

}  // namespace mhgame::app
