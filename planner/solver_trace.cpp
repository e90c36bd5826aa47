// StderrTrace: the solver trace's events as text lines (see solver_trace.hpp).
#include "planner/solver_trace.hpp"

#include <typeinfo>

namespace mhgame::planner {

namespace {
// The knots of each constraint in the working set, one line each.
void print_working_set(std::FILE* out, const std::vector<std::vector<char>>& W) {
  for (size_t c = 0; c < W.size(); ++c) {
    std::fprintf(out, "    W c%zu:", c);
    for (size_t t = 0; t < W[c].size(); ++t)
      if (W[c][t]) std::fprintf(out, " %zu", t);
    std::fprintf(out, "\n");
  }
}

long working_set_size(const std::vector<std::vector<char>>& W) {
  long n = 0;
  for (const auto& w : W)
    for (char b : w) n += b ? 1 : 0;
  return n;
}
}  // namespace

void StderrTrace::on_constraint(const ConstraintTraceEvent& e) {
  const Constraint& con = e.constraint;
  std::fprintf(out_, "  con %ld: owner %ld %s %s knots %ld-%ld g0 %.4f\n",
               static_cast<long>(e.index), static_cast<long>(con.owner),
               typeid(*con.function).name(), con.kind == ConstraintKind::Equality ? "eq" : "ineq",
               static_cast<long>(con.first_knot), static_cast<long>(e.last_knot), e.value_at_x0);
}

void StderrTrace::on_lq_solve(const LqSolveTraceEvent& e) {
  const long nw = working_set_size(e.working_set);
  if (e.primal_dual) {
    std::fprintf(out_, "  pdas it %ld: |W| %ld status %d pivot %.1e\n",
                 static_cast<long>(e.iteration), nw, static_cast<int>(e.status), e.min_pivot_ratio);
  } else {
    std::fprintf(out_, "  as it %ld: |W| %ld status %d (stage %ld player %ld) pivot %.1e feas %d\n",
                 static_cast<long>(e.iteration), nw, static_cast<int>(e.status),
                 static_cast<long>(e.failed_stage), static_cast<long>(e.failed_player),
                 e.min_pivot_ratio, e.phase1 ? 0 : 1);
  }
  if (working_sets_ && (e.primal_dual || e.status != LqStatus::Ok))
    print_working_set(out_, e.working_set);
}

void StderrTrace::on_row_excluded(const RowExcludedTraceEvent& e) {
  std::fprintf(out_, "    excluded c %ld t %ld (phase 1: %d) value %.3e\n",
               static_cast<long>(e.constraint), static_cast<long>(e.knot), e.phase1 ? 1 : 0,
               e.linearised_value);
}

void StderrTrace::on_dual_check(const DualCheckTraceEvent& e) {
  std::fprintf(out_, "    dual violation %.3e at c %ld t %ld\n", e.dual_violation,
               static_cast<long>(e.constraint), static_cast<long>(e.knot));
}

void StderrTrace::on_outer_iteration(const OuterIterationTraceEvent& e) {
  const SolveStats& s = e.stats;
  std::fprintf(out_,
               "outer %ld: as %s step %.3e feas %.3e compl %.3e dual %.3e (cyc %.3e) lq %ld "
               "active %ld reg %.2e\n",
               static_cast<long>(e.iteration), to_string(e.active_set), s.stationarity,
               s.feasibility, s.complementarity, s.dual_violation, e.cycling_dual_violation,
               static_cast<long>(s.lq_solves), static_cast<long>(s.active_constraints),
               e.max_regularisation);
}

void StderrTrace::on_line_search(const LineSearchTraceEvent& e) {
  std::fprintf(out_, "  line search: phi0 %.3e alpha %.3e accepted %d\n", e.phi0, e.alpha,
               e.accepted ? 1 : 0);
}

}  // namespace mhgame::planner
