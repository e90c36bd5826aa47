// `mhgame replay DIR [--update] [--tolerance] [--case NAME] [--out DIR]`: re-runs the fixed
// traffic seeds of a replay folder (tests/replay/) and compares them with their golden records.
#include <spdlog/spdlog.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <set>
#include <sstream>

#include "app/cli.hpp"
#include "app/command.hpp"
#include "common/config.hpp"
#include "replay/replay_case.hpp"
#include "sim/closed_loop.hpp"
#include "sim/scenario_config.hpp"
#include "sim/sim_error.hpp"

namespace mhgame::app {

namespace {

namespace fs = std::filesystem;

struct ReplayArgs {
  std::string dir;
  std::string out = "out/replay";
  bool update = false;
  bool tolerance = false;
  std::vector<std::string> only;
};

struct LoadedCase {
  sim::ReplayCase c;
  sim::ScenarioConfig cfg;
};

std::string indent(const std::string& text, const std::string& pad) {
  std::string out = pad;
  for (char ch : text) {
    out += ch;
    if (ch == '\n') out += pad;
  }
  return out;
}

// Formatted here: SUMO changes std::cout's precision and format flags.
std::string number(double v) {
  std::ostringstream o;
  o << v;
  return o.str();
}

std::string seconds(double s) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(1) << s << " s";
  return o.str();
}

// A golden record: a JSON object (anything else is named as a broken record, not a raw
// JSON exception).
nlohmann::json readJson(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read " + path);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(path + ": not valid JSON: " + e.what());
  }
  if (!j.is_object())
    throw std::runtime_error(path + ": not a golden record (a JSON object expected, found " +
                             std::string(j.type_name()) + "); re-bless with --update");
  return j;
}

void writeText(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary);
  f << text;
  if (!f) throw std::runtime_error("cannot write " + path);
}

int runReplay(const ReplayArgs& a) {
  // Load and check every case before running any: a configuration error (exit 2) comes first.
  std::vector<LoadedCase> cases;
  const std::set<std::string> wanted(a.only.begin(), a.only.end());
  std::set<std::string> missing = wanted;
  for (const auto& file : sim::listReplayCases(a.dir)) {
    sim::ReplayCase c = sim::loadReplayCase(file);
    if (!wanted.empty() && !wanted.count(c.name)) continue;
    missing.erase(c.name);
    sim::ScenarioConfig cfg = sim::loadReplayScenario(c);
    cases.push_back({std::move(c), std::move(cfg)});
  }
  if (!missing.empty())
    throw config::ConfigError(a.dir, "", "no replay case named '" + *missing.begin() + "'");

  const sim::ReplayMode mode = a.tolerance ? sim::ReplayMode::kTolerance : sim::ReplayMode::kHash;
  std::cout << "replay: " << cases.size() << " case" << (cases.size() == 1 ? "" : "s") << " from "
            << a.dir << " ("
            << (a.update      ? "update: re-blessing the golden records"
                : a.tolerance ? "tolerance mode: metrics and checkpoints"
                              : "exact: trajectory hash")
            << "), outputs in " << a.out << "/\n"
            << std::flush;

  const auto suite0 = std::chrono::steady_clock::now();
  int passed = 0, failed = 0, changed = 0, unchanged = 0;
  bool input_error = false;
  const std::size_t n = cases.size();
  for (std::size_t i = 0; i < n; ++i) {
    const auto& [c, cfg] = cases[i];
    const std::string tag = "[" + std::to_string(i + 1) + "/" + std::to_string(n) + "] " + c.name;
    std::cout << tag << ": " << c.scenario << ", seed " << c.seed << ", "
              << sim::variantName(cfg.planner.variant) << ", " << number(cfg.episode.duration_s)
              << " s ...\n"
              << std::flush;
    const std::string out_dir = a.out + "/" + c.name;
    std::error_code ec;
    fs::remove_all(out_dir, ec);
    const auto t0 = std::chrono::steady_clock::now();
    sim::EpisodeResult r;
    try {
      r = sim::runEpisode(cfg, c.seed, out_dir);
    } catch (const sim::SimError& e) {
      r.end_reason = e.kind() == sim::SimError::Kind::kInput ? "input_error" : "sumo_error";
      r.message = e.what();
      r.exit_code = e.exitCode();
    }
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (r.exit_code != 0) {
      input_error = input_error || r.exit_code == kExitUsage;
      ++failed;
      std::cout << tag << ": ERROR (" << r.end_reason << ": " << r.message << ") " << seconds(wall)
                << "\n";
      continue;
    }
    const auto rows = sim::readStepsTrajectory(out_dir + "/steps.csv");
    const nlohmann::json now = sim::makeGoldenRecord(c, cfg, r.summary, rows);
    const std::string golden_path = sim::goldenJsonPath(c);
    const std::string traj_path = sim::goldenTrajectoryPath(c);
    const bool have_golden = fs::exists(golden_path);
    const std::string hash = now["trajectory"]["sha256"].get<std::string>().substr(0, 12);
    const std::string result_info = ", " + std::to_string(rows.size()) + " steps, hash " + hash +
                                    ", " + now.value("end_reason", "") + ") " + seconds(wall);

    if (a.update) {
      if (!have_golden) {
        std::cout << tag << ": new golden record (" << c.name << ".golden.json" << result_info
                  << "\n";
        ++changed;
      } else {
        const nlohmann::json old = readJson(golden_path);
        std::vector<sim::TrajectoryRow> old_rows;
        try {
          old_rows = sim::readCanonicalTrajectory(traj_path);
        } catch (const std::exception& e) {
          spdlog::warn("{}", e.what());
        }
        const auto cmp =
            sim::compareWithGolden(old, old_rows, now, rows, sim::ReplayMode::kHash, c.tolerance);
        if (cmp.pass) {
          std::cout << tag << ": unchanged (" << c.name << ".golden.json" << result_info << "\n";
          ++unchanged;
        } else {
          std::cout << tag << ": updated (" << c.name << ".golden.json" << result_info << "\n";
          for (const auto& f : cmp.failures) std::cout << indent(f, "      ") << "\n";
          ++changed;
        }
        for (const auto& note : cmp.notes) std::cout << indent(note, "      ") << "\n";
      }
      std::ostringstream js;
      js << std::setw(2) << now << "\n";
      writeText(golden_path, js.str());
      writeText(traj_path, sim::canonicalText(rows));
      continue;
    }

    if (!have_golden) {
      ++failed;
      std::cout << tag << ": FAIL: no golden record " << golden_path
                << " (bless it with `mhgame replay " << a.dir << " --update`)" << result_info
                << "\n";
      continue;
    }
    nlohmann::json golden;
    try {
      golden = readJson(golden_path);
    } catch (const std::runtime_error& e) {
      ++failed;
      std::cout << tag << ": FAIL: " << e.what() << result_info << "\n";
      continue;
    }
    std::vector<sim::TrajectoryRow> golden_rows;
    try {
      golden_rows = sim::readCanonicalTrajectory(traj_path);
    } catch (const std::exception& e) {
      spdlog::warn("{} (no step-by-step comparison)", e.what());
    }
    const auto cmp = sim::compareWithGolden(golden, golden_rows, now, rows, mode, c.tolerance);
    if (cmp.pass) {
      ++passed;
      std::cout << tag << ": ok (" << (a.tolerance ? "within tolerances" : "identical")
                << result_info << "\n";
    } else {
      ++failed;
      std::cout << tag << ": FAIL (" << (a.tolerance ? "outside tolerances" : "differs")
                << result_info << "\n";
      for (const auto& f : cmp.failures) std::cout << indent(f, "      ") << "\n";
      std::cout << "      outputs of the new run: " << out_dir << "/ (steps.csv, summary.json)\n";
    }
    for (const auto& note : cmp.notes) std::cout << indent(note, "      ") << "\n";
  }

  const double total =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - suite0).count();
  if (a.update) {
    std::cout << "replay: " << changed << " golden record" << (changed == 1 ? "" : "s")
              << " written with changes, " << unchanged << " unchanged"
              << (failed ? ", " + std::to_string(failed) + " failed to run" : "") << " ("
              << seconds(total) << ")\n";
  } else {
    std::cout << "replay: " << passed << " of " << n << " cases passed"
              << (failed ? ", " + std::to_string(failed) + " failed" : "") << " (" << seconds(total)
              << ")\n";
    if (failed)
      std::cout << "replay: if the change is intended, re-bless with `mhgame replay " << a.dir
                << " --update` and review the diff of the golden records\n";
  }
  if (input_error) return kExitUsage;
  return failed ? kExitFailure : kExitOk;
}

}  // namespace

void addReplayCommand(CLI::App& app, CommonOptions& /*opts*/, Action& action) {
  auto args = std::make_shared<ReplayArgs>();
  CLI::App* cmd = app.add_subcommand(
      "replay",
      "Re-run the fixed traffic seeds of a replay folder (e.g. tests/replay) and compare them "
      "with their golden records");
  cmd->add_option("dir", args->dir, "Replay folder with NAME.case.yaml files")->required();
  cmd->add_flag("--update", args->update,
                "Re-bless: write the golden records from this build and print what changed");
  cmd->add_flag("--tolerance", args->tolerance,
                "Compare metrics and checkpoints within the case's tolerances instead of the "
                "trajectory hash (for other compilers or platforms)");
  cmd->add_option("--case", args->only, "Only this case (repeatable)")
      ->type_name("NAME")
      ->allow_extra_args(false);
  cmd->add_option("--out", args->out, "Folder for the runs' outputs (one subfolder per case)")
      ->default_str("out/replay");
  cmd->get_option("--tolerance")->excludes("--update");
  cmd->callback([args, &action] { action = [args] { return runReplay(*args); }; });
}

}  // namespace mhgame::app
