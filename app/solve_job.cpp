// `mhgame solve`'s job: scene config -> game -> solve -> files.
#include "app/solve_job.hpp"
#include "common/version.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>

namespace mhgame::app {

namespace fs = std::filesystem;
using planner::Index;

SolveJob runSolve(const SolveScene& config) {
  SolveJob job{config, planner::buildGame(toScene(config)), {}};
  planner::GameSolver solver(job.game.problem, config.solver);
  job.result = solver.solve(job.game.problem);
  return job;
}

namespace {

std::ofstream openOut(const std::string& path) {
  std::ofstream f(path);
  if (!f) throw std::runtime_error("cannot write " + path + " (is the folder writable?)");
  f << std::setprecision(10);
  return f;
}

void closeOut(std::ofstream& f, const std::string& path) {
  f.close();
  if (!f) throw std::runtime_error("writing " + path + " failed (disk full?)");
}

}  // namespace

nlohmann::json solveStats(const SolveJob& job) {
  const auto& r = job.result;
  const auto& s = r.stats;
  const auto& p = job.game.problem;
  nlohmann::json j;
  j["status"] = planner::to_string(r.status);
  j["message"] = r.message;
  j["converged"] = r.status == planner::SolveStatus::Converged;
  // The returned plan's verdict (planner::PlanVerdict): feasible or not, apart from whether it
  // is an equilibrium (docs/solver.md, "Plan verdict and best iterate").
  const auto& v = r.verdict;
  j["plan_feasible"] = v.primal_feasible;
  j["max_violation"] = v.max_violation;
  j["worst_constraint"] = v.worst_constraint;
  j["worst_knot"] = v.worst_knot;
  j["dynamics_violation"] = v.dynamics_violation;
  j["equilibrium"] = v.equilibrium;
  j["stage_equilibrium"] = planner::to_string(job.config.solver.stage_equilibrium);
  j["kkt_residual"] = s.kkt_residual;
  j["stationarity"] = s.stationarity;
  j["feasibility"] = s.feasibility;
  j["complementarity"] = s.complementarity;
  j["dual_violation"] = s.dual_violation;
  j["lq_residual"] = s.lq_residual;
  j["max_regularisation"] = s.max_regularisation;
  j["regularised_stages"] = s.regularised_stages;
  j["outer_iterations"] = s.outer_iterations;
  j["lq_solves"] = s.lq_solves;
  // Backward-pass stages computed over those LQ solves (of lq_solves x knots: an active-set
  // step recomputes only the stages up to the last knot whose working-set rows changed).
  j["lq_stages"] = s.lq_stages;
  j["active_constraints"] = s.active_constraints;
  j["time_total_s"] = s.time_total;
  j["time_over_budget_s"] = s.time_over_budget;
  j["time_data_s"] = s.time_data;
  j["time_lq_s"] = s.time_lq;
  j["time_lq_multipliers_s"] = s.time_lq_multipliers;
  j["knots"] = p.horizon;
  j["dt"] = p.dt;
  nlohmann::json agents = nlohmann::json::object();
  for (size_t a = 0; a < job.game.agent_names.size(); ++a) {
    const Index xo = p.dynamics.state_offset(static_cast<Index>(a));
    double vmin = 1e300, vmax = -1e300, vsum = 0;
    for (const auto& x : r.xs) {
      vmin = std::min(vmin, x(xo + 3));
      vmax = std::max(vmax, x(xo + 3));
      vsum += x(xo + 3);
    }
    nlohmann::json aj;
    aj["politeness"] = job.game.politeness[a];
    if (!r.xs.empty()) {
      aj["min_speed"] = vmin;
      aj["max_speed"] = vmax;
      aj["mean_speed"] = vsum / static_cast<double>(r.xs.size());
      aj["final_p_lat"] = r.xs.back()(xo + 0);
      aj["final_p_long"] = r.xs.back()(xo + 1);
    }
    agents[job.game.agent_names[a]] = aj;
  }
  j["agents"] = agents;
  return j;
}

void writeSolveOutputs(const SolveJob& job, const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw std::runtime_error("cannot create output folder " + dir + ": " + ec.message());
  const auto& p = job.game.problem;
  const auto& r = job.result;
  {
    const std::string path = dir + "/trajectory.csv";
    auto f = openOut(path);
    f << "agent,knot,t,p_lat,p_long,v_lat,v_long,a_lat,a_long\n";
    for (size_t a = 0; a < job.game.agent_names.size(); ++a) {
      const Index xo = p.dynamics.state_offset(static_cast<Index>(a));
      const Index uo = p.dynamics.control_offset(static_cast<Index>(a));
      for (size_t t = 0; t < r.xs.size(); ++t) {
        const auto& x = r.xs[t];
        f << job.game.agent_names[a] << ',' << t << ',' << static_cast<double>(t) * p.dt << ','
          << x(xo) << ',' << x(xo + 1) << ',' << x(xo + 2) << ',' << x(xo + 3) << ',';
        if (t < r.us.size()) {
          f << r.us[t](uo) << ',' << r.us[t](uo + 1);
        } else {
          f << ',';  // no control at the terminal knot
        }
        f << '\n';
      }
    }
    closeOut(f, path);
  }
  {
    const std::string path = dir + "/multipliers.csv";
    auto f = openOut(path);
    f << "owner,other,knot,multiplier,in_working_set\n";
    for (const auto& c : job.game.collisions) {
      const size_t ci = static_cast<size_t>(c.constraint);
      if (ci >= r.multipliers.size()) continue;
      for (Index t = 0; t < r.multipliers[ci].size(); ++t) {
        const bool in_ws = ci < r.working_set.size() &&
                           static_cast<size_t>(t) < r.working_set[ci].size() &&
                           r.working_set[ci][static_cast<size_t>(t)];
        f << job.game.agent_names[static_cast<size_t>(c.owner)] << ','
          << job.game.agent_names[static_cast<size_t>(c.other)] << ',' << t << ','
          << r.multipliers[ci](t) << ',' << (in_ws ? 1 : 0) << '\n';
      }
    }
    closeOut(f, path);
  }
  {
    const std::string path = dir + "/stats.json";
    auto f = openOut(path);
    f << solveStats(job).dump(2) << '\n';
    closeOut(f, path);
  }
  {
    const std::string path = dir + "/config.yaml";
    auto f = openOut(path);
    f << "# effective config (after --set overrides), written by mhgame solve\n"
      << sceneToYaml(job.config);
    closeOut(f, path);
  }
}

bool plotTrajectories(const std::vector<std::string>& runs, const SolveScene& config,
                      const std::string& out_png, const std::string& title) {
  const std::string script = sourceDir() + "/scripts/plot_solve.py";
  const char* py_env = std::getenv("MHGAME_PYTHON");
  const std::string python = py_env ? py_env : "/usr/bin/python3";
  std::ostringstream lanes;
  for (size_t i = 0; i < config.lanes.centers.size(); ++i)
    lanes << (i ? "," : "") << config.lanes.centers[i];
  auto quote = [](const std::string& s) {
    std::string q = "'";
    for (char ch : s) q += ch == '\'' ? std::string("'\\''") : std::string(1, ch);
    return q + "'";
  };
  std::string cmd = quote(python) + " " + quote(script) + " --out " + quote(out_png) +
                    " --lanes=" + quote(lanes.str()) + " --lane-width " +
                    std::to_string(config.lanes.width) + " --title " + quote(title);
  for (const auto& r : runs) cmd += " " + quote(r);
  const std::string log = out_png + ".log";
  cmd += " >" + quote(log) + " 2>&1";
  const int rc = std::system(cmd.c_str());
  if (rc != 0) {
    std::ifstream in(log);
    std::stringstream ss;
    ss << in.rdbuf();
    spdlog::warn("plot {} not made (exit {}): {}", out_png, rc, ss.str());
    return false;
  }
  fs::remove(log);
  return true;
}

}  // namespace mhgame::app
