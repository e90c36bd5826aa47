// SolverOptions' one description: validate() names the option and its range, and the docs
// table (docs/solver_options.md) lists every option with the struct's real default.
#include "planner/solver_options.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

namespace mhgame::planner {
namespace {

struct BadOption {
  const char* label;
  std::function<void(SolverOptions&)> set;
  std::string message;  // part of the InvalidProblem message
};
void PrintTo(const BadOption& b, std::ostream* os) {
  *os << b.label;
}

class BadOptions : public ::testing::TestWithParam<BadOption> {};

TEST_P(BadOptions, ValidateNamesTheOptionAndItsRange) {
  SolverOptions o;
  GetParam().set(o);
  try {
    o.validate();
    FAIL() << "accepted: " << GetParam().label;
  } catch (const InvalidProblem& e) {
    EXPECT_NE(std::string(e.what()).find(GetParam().message), std::string::npos) << e.what();
  }
}

INSTANTIATE_TEST_SUITE_P(
    Table, BadOptions,
    ::testing::Values(
        BadOption{"outer_zero", [](SolverOptions& o) { o.max_outer_iterations = 0; },
                  "max_outer_iterations must be in [1, 100000], got 0"},
        BadOption{"lq_solves_zero", [](SolverOptions& o) { o.max_lq_solves = 0; },
                  "max_lq_solves must be in [1, 10000000]"},
        BadOption{"negative_tolerance", [](SolverOptions& o) { o.tol_step = -1; },
                  "must be in (0, 1], got -1"},
        BadOption{"feasibility_zero", [](SolverOptions& o) { o.tol_feasibility = 0; },
                  "tol_feasibility"},
        BadOption{"complementarity_nan",
                  [](SolverOptions& o) { o.tol_complementarity = std::nan(""); },
                  "tol_complementarity"},
        BadOption{"dual_zero", [](SolverOptions& o) { o.tol_dual = 0; }, "tol_dual must be > 0"},
        BadOption{"budget_infinite", [](SolverOptions& o) { o.time_budget_seconds = INFINITY; },
                  "time_budget_seconds must be in [0, 1e+06]"},
        BadOption{"shrinking_cap", [](SolverOptions& o) { o.max_step_growth = 0.5; },
                  "max_step_growth must be in [1, 1000], got 0.5"},
        BadOption{"negative_stall", [](SolverOptions& o) { o.max_stalled_iterations = -1; },
                  "max_stalled_iterations must be in [0, 100000]"},
        BadOption{"no_line_search", [](SolverOptions& o) { o.max_line_search_steps = 0; },
                  "max_line_search_steps must be >= 1"},
        BadOption{"dual_infeasible_zero",
                  [](SolverOptions& o) { o.max_dual_infeasible_iterations = 0; },
                  "max_dual_infeasible_iterations must be >= 1"},
        BadOption{"singular_tol_one", [](SolverOptions& o) { o.lq.singular_tol = 1; },
                  "lq.singular_tol must be in [1e-16, 0.001]"},
        BadOption{"unknown_concept",
                  [](SolverOptions& o) { o.stage_equilibrium = static_cast<StageEquilibrium>(7); },
                  "stage_equilibrium must be one of nash, constraint_preserving"}),
    [](const ::testing::TestParamInfo<BadOption>& param_info) { return param_info.param.label; });

TEST(SolverOptions, DefaultsAndTheRangesEndsAreValid) {
  EXPECT_NO_THROW(SolverOptions{}.validate());
  SolverOptions o;
  o.max_outer_iterations = 100000;
  o.max_step = 0;  // no cap
  o.max_step_growth = 1;
  o.time_budget_seconds = 0;
  o.tol_step = o.tol_feasibility = o.tol_complementarity = 1;
  o.primal_dual_iterations = 0;
  o.lq.singular_tol = 1e-16;
  EXPECT_NO_THROW(o.validate());
}

// The table of docs/solver_options.md between these markers is solverOptionsTable().
// MHGAME_UPDATE_DOCS=1 rewrites it.
constexpr const char* kBegin = "<!-- solver-options-table:begin (generated) -->\n";
constexpr const char* kEnd = "<!-- solver-options-table:end -->";

std::string docsPath() {
  return std::string(MHGAME_SOURCE_DIR) + "/docs/solver_options.md";
}

TEST(SolverOptionsDocs, TheTableIsCurrent) {
  std::ifstream in(docsPath());
  ASSERT_TRUE(in) << docsPath();
  std::stringstream ss;
  ss << in.rdbuf();
  std::string text = ss.str();
  const auto b = text.find(kBegin), e = text.find(kEnd);
  ASSERT_NE(b, std::string::npos) << "no begin marker in " << docsPath();
  ASSERT_NE(e, std::string::npos) << "no end marker in " << docsPath();
  const auto from = b + std::string(kBegin).size();
  const std::string table = text.substr(from, e - from);
  const std::string expected = solverOptionsTable();
  if (table != expected && std::getenv("MHGAME_UPDATE_DOCS")) {
    text.replace(from, e - from, expected);
    std::ofstream(docsPath()) << text;
    return;
  }
  EXPECT_EQ(table, expected) << docsPath() << " is stale; rerun with MHGAME_UPDATE_DOCS=1 "
                             << "planner_tests --gtest_filter=SolverOptionsDocs.*";
}

// The row of a member: key, member, default as the table prints them.
std::string row(const std::string& table, const std::string& member) {
  const auto at = table.find("`" + member);
  if (at == std::string::npos) return "";
  const auto start = table.rfind('\n', at) + 1;
  return table.substr(start, table.find('\n', at) - start);
}

TEST(SolverOptionsDocs, EveryMemberHasARowWithItsDefault) {
  const std::string table = solverOptionsTable();
  const SolverOptions d;
  // Every member of SolverOptions (lq: only the key singular_tol), with the default written out.
  const std::vector<std::pair<std::string, std::string>> members = {
      {"stage_equilibrium", "nash"},
      {"max_outer_iterations", "100"},
      {"max_lq_solves", "2000"},
      {"max_active_set_iterations", "200"},
      {"time_budget_seconds", "0"},
      {"tol_step", "1e-06"},
      {"tol_dual", "1e-08"},
      {"max_line_search_steps", "12"},
      {"max_step", "5"},
      {"max_step_growth", "2"},
      {"batch_drops", "false"},
      {"primal_dual_iterations", "20"},
      {"primal_dual_adds", "per_run"},
      {"bisect_singular_batches", "false"},
      {"max_phase1_exclusions", "0"},
      {"constraint_curvature", "true"},
      {"max_dual_infeasible_iterations", "10"},
      {"max_stalled_iterations", "10"},
      {"lq.singular_tol", "1e-11"},
  };
  for (const auto& [member, value] : members) {
    const std::string r = row(table, member);
    ASSERT_FALSE(r.empty()) << member << " has no row in\n" << table;
    EXPECT_NE(r.find("| " + value + " |"), std::string::npos) << r;
  }
  // The tolerances share one key and one row, so their defaults must be one value.
  EXPECT_NE(row(table, "tol_step").find("tol_feasibility, tol_complementarity"), std::string::npos);
  EXPECT_EQ(d.tol_feasibility, d.tol_step);
  EXPECT_EQ(d.tol_complementarity, d.tol_step);
  // 16 config keys and 3 library-only options, one row each.
  size_t rows = 0, library = 0;
  for (size_t at = table.find("\n| "); at != std::string::npos; at = table.find("\n| ", at + 1)) {
    ++rows;
    if (table.compare(at + 3, 14, "(library only)") == 0) ++library;
  }
  EXPECT_EQ(rows, 19u) << table;
  EXPECT_EQ(library, 3u) << table;
}

}  // namespace
}  // namespace mhgame::planner
