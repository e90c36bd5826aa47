#include "sim/receding_solver.hpp"

#include <utility>

namespace mhgame::sim {

SolveWorker::SolveWorker() : thread_([this] { loop(); }) {}

SolveWorker::~SolveWorker() {
  {
    std::lock_guard<std::mutex> lock(m_);
    quit_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

void SolveWorker::start(std::function<void()> task) {
  {
    std::lock_guard<std::mutex> lock(m_);
    task_ = std::move(task);
    error_ = nullptr;
    busy_ = true;
  }
  cv_.notify_all();
}

void SolveWorker::wait() {
  std::unique_lock<std::mutex> lock(m_);
  cv_.wait(lock, [this] { return !busy_; });
  if (error_) std::rethrow_exception(std::exchange(error_, nullptr));
}

void SolveWorker::loop() {
  std::unique_lock<std::mutex> lock(m_);
  for (;;) {
    cv_.wait(lock, [this] { return quit_ || (busy_ && task_); });
    if (quit_) return;
    std::function<void()> task = std::move(task_);
    task_ = nullptr;
    lock.unlock();
    std::exception_ptr error;
    try {
      task();
    } catch (...) {
      error = std::current_exception();
    }
    lock.lock();
    error_ = error;
    busy_ = false;
    cv_.notify_all();
  }
}

RecedingHorizonSolver::RecedingHorizonSolver(ReplanProtocol protocol)
    : protocol_(std::move(protocol)) {
  if (protocol_.shift < 1) protocol_.shift = 1;
  if (protocol_.threads < 1) protocol_.threads = 1;
}

RecedingHorizonSolver::RecedingHorizonSolver(planner::SolverOptions options, planner::Index shift,
                                             std::optional<planner::SolverOptions> retry,
                                             bool sticky)
    : RecedingHorizonSolver(ReplanProtocol{std::move(options), std::move(retry), shift, sticky}) {}

namespace {
bool converged(const planner::SolveResult& r) {
  return r.status == planner::SolveStatus::Converged;
}
// A result the closed loop can take: an equilibrium, or a plan that satisfies every constraint.
bool usable(const planner::SolveResult& r) {
  return converged(r) || r.verdict.primal_feasible;
}
// A result that is not an equilibrium as the next replan's warm start: its working-set rows with
// a negative multiplier (which a dual-infeasible or capped solve can end with) leave the
// working set, and their multipliers are 0. The active set starts from the rest.
void dropDualInfeasibleRows(planner::SolveResult& r) {
  for (size_t c = 0; c < r.multipliers.size() && c < r.working_set.size(); ++c) {
    planner::Vector& mu = r.multipliers[c];
    std::vector<char>& w = r.working_set[c];
    for (planner::Index t = 0; t < mu.size() && static_cast<size_t>(t) < w.size(); ++t)
      if (mu(t) < 0.0) {
        mu(t) = 0.0;
        w[static_cast<size_t>(t)] = 0;
      }
  }
}
// A fresh attempt for the hard solves of the same replan: only what the replan has already
// tried (the lane-change guess) carries over.
void restart(RecedingHorizonSolver::Attempt& a) {
  const bool guess_tried = a.guess_tried;
  a = RecedingHorizonSolver::Attempt{};
  a.guess_tried = guess_tried;
}
void addStats(planner::SolveStats& to, const planner::SolveStats& from) {
  to.outer_iterations += from.outer_iterations;
  to.lq_solves += from.lq_solves;
  to.lq_stages += from.lq_stages;
  to.time_total += from.time_total;
  to.time_data += from.time_data;
  to.time_lq += from.time_lq;
  to.time_lq_multipliers += from.time_lq_multipliers;
}

// Of the two solves of a retry (`ok2`: the second ran, did not throw and converged), the result
// taken into `a` (its stats, the message saying which, the LQ solves of the other): under
// kFewestLqSolves the one that converged in fewer LQ solves, else the first if it converged, else
// the second with both solves' stats. Returns whether the second was taken.
bool takeResult(RecedingHorizonSolver::Attempt& a, planner::SolveResult&& r1,
                planner::SolveResult&& r2, bool second_ran, bool ok2, bool fewest,
                const std::string& second_name) {
  const bool ok1 = converged(r1);
  const auto retried_after = [&](planner::SolveStatus first_status) {
    return "retried under " + second_name + " after " + planner::to_string(first_status);
  };
  bool taken_second = false;
  if (fewest) {
    // (When the first did not converge the second ran, and did not throw: rethrown before.)
    taken_second = ok2 ? !ok1 || r2.stats.lq_solves < r1.stats.lq_solves : !ok1;
    // The solve not taken may have been stopped (when, is a matter of timing with two
    // threads): its LQ solves are counted apart, and the message does not use its status
    // unless neither converged (then neither was stopped).
    a.other_lq_solves = taken_second ? r1.stats.lq_solves : r2.stats.lq_solves;
    const planner::SolveStatus first_status = r1.status;
    a.result = taken_second ? std::move(r2) : std::move(r1);
    if (taken_second)
      a.result.message =
          (ok2 ? "solved under " + second_name + ", which converged first (fewer LQ solves)"
               : retried_after(first_status)) +
          (a.result.message.empty() ? "" : ": " + a.result.message);
  } else if (ok1) {
    a.other_lq_solves = second_ran ? r2.stats.lq_solves : 0;  // stopped (two threads)
    a.result = std::move(r1);
  } else {
    taken_second = true;
    a.result = std::move(r2);
    addStats(a.result.stats, r1.stats);  // neither solve was stopped
    a.result.message =
        retried_after(r1.status) + (a.result.message.empty() ? "" : ": " + a.result.message);
  }
  return taken_second;
}
}  // namespace

RecedingHorizonSolver::Attempt RecedingHorizonSolver::solve(
    const planner::MultiHypothesisScene& scene, const std::string& key) {
  Attempt a;
  last_call_key_ = key;
  std::optional<planner::SolveResult> elastic_first;  // a warm elastic solve that gave no plan
  if (protocol_.elastic_weight > 0 && last_elastic_ && last_key_ == key) {
    const planner::WarmStart from{&*last_elastic_, protocol_.shift};
    a.elastic_tried = true;
    if (solveElastic(scene, a, &from)) {
      a.elastic_warm = true;  // (a.warm: solveElastic says whether from the warm start)
      keepWarmStart(a, key, false);
      return a;
    }
    // The hard solves (cold) and their elastic retry follow; the failed solve's LQ solves and
    // message stay in the attempt.
    elastic_first = std::move(a.result);
    restart(a);
  }
  solveHard(scene, key, a, elastic_first ? &*elastic_first : nullptr);
  return a;
}

bool RecedingHorizonSolver::retryHard(const planner::MultiHypothesisScene& scene, Attempt& a) {
  if (!a.elastic_warm) return false;
  planner::SolveResult before = std::move(a.result);
  before.message += " (its plan not taken)";
  restart(a);
  solveHard(scene, last_call_key_, a, &before);
  return usable(a.result);
}

void RecedingHorizonSolver::solveHard(const planner::MultiHypothesisScene& scene,
                                      const std::string& key, Attempt& a,
                                      const planner::SolveResult* elastic_first) {
  planner::WarmStart warm;
  const auto& retry = protocol_.retry;
  if (last_ && last_key_ == key) {
    warm.previous = &*last_;
    warm.shift = protocol_.shift;
    a.warm = true;
    a.retry_first = protocol_.sticky && retry && last_by_retry_;
  }
  bool taken_second = false;
  try {
    const auto game = planner::buildGame(scene);
    if (!solver_ || solver_key_ != key) {
      solver_ = std::make_unique<planner::GameSolver>(game.problem, protocol_.first);
      second_solver_.reset();
      if (retry) second_solver_ = std::make_unique<planner::GameSolver>(game.problem, *retry);
      solver_key_ = key;
    }
    const planner::SolverOptions& first = a.retry_first ? *retry : protocol_.first;
    solver_->set_options(first);
    if (!retry) {
      a.result = solver_->solve(game.problem, warm);
    } else {
      const planner::SolverOptions& second = a.retry_first ? protocol_.first : *retry;
      second_solver_->set_options(second);
      const bool fewest = protocol_.choice == RetryChoice::kFewestLqSolves;
      // Each solve lowers the other's cap to the count at which the other could still be
      // taken: a solve is stopped only when its result can no longer be, so the taken result
      // does not depend on whether the two run one after the other or at once.
      planner::SolveControl first_cap, second_cap;
      planner::SolveResult r1 = solver_->make_result(), r2 = second_solver_->make_result();
      std::exception_ptr second_error;
      bool second_ran = false;
      auto solve_second = [&] {
        try {
          second_solver_->solve(game.problem, r2, warm, &second_cap);
          if (fewest && converged(r2)) first_cap.lower_to(r2.stats.lq_solves);
        } catch (...) {
          second_error = std::current_exception();
        }
      };
      auto solve_first = [&] {
        solver_->solve(game.problem, r1, warm, &first_cap);
        if (converged(r1)) second_cap.lower_to(fewest ? r1.stats.lq_solves - 1 : 0);
      };
      if (protocol_.threads >= 2) {
        if (!worker_) worker_ = std::make_unique<SolveWorker>();
        second_ran = true;
        worker_->start(solve_second);
        try {
          solve_first();
        } catch (...) {
          second_cap.lower_to(0);
          worker_->wait();
          throw;
        }
        worker_->wait();
      } else {
        solve_first();
        if (second_cap.max_lq_solves.load() > 0) {
          second_ran = true;
          solve_second();
        }
      }
      if (second_error && (fewest || !converged(r1))) std::rethrow_exception(second_error);
      taken_second = takeResult(a, std::move(r1), std::move(r2), second_ran,
                                second_ran && !second_error && converged(r2), fewest,
                                std::string(planner::to_string(second.stage_equilibrium)));
      a.retried = taken_second;
    }
    if (a.retry_first && !taken_second)
      a.result.message =
          "solved under " + std::string(planner::to_string(retry->stage_equilibrium)) +
          " first (sticky retry)" + (a.result.message.empty() ? "" : ": " + a.result.message);
  } catch (const std::exception& ex) {
    a.result = planner::SolveResult{};
    a.result.status = planner::SolveStatus::NumericalFailure;
    a.result.message = ex.what();
    a.threw = true;
    solver_.reset();
    second_solver_.reset();
  }
  if (protocol_.elastic_weight > 0 && !usable(a.result) && !a.threw) elasticRetry(scene, a);
  if (elastic_first) {  // (after the elastic retry, whose result has its own message)
    addStats(a.result.stats, elastic_first->stats);
    a.result.message = elastic_first->message + "; then cold" +
                       (a.result.message.empty() ? "" : ": " + a.result.message);
  }
  keepWarmStart(a, key, a.retry_first != taken_second);
}

bool RecedingHorizonSolver::retryElastic(const planner::MultiHypothesisScene& scene, Attempt& a) {
  if (!(protocol_.elastic_weight > 0) || a.elastic_tried || a.threw) return false;
  elasticRetry(scene, a);
  if (a.elastic) keepWarmStart(a, last_call_key_, false);
  return a.elastic;
}

void RecedingHorizonSolver::keepWarmStart(const Attempt& a, const std::string& key, bool by_retry) {
  last_.reset();
  last_elastic_.reset();
  last_by_retry_ = false;
  if (!usable(a.result)) return;
  auto& kept = a.elastic ? last_elastic_ : last_;
  kept = a.result;
  if (!converged(a.result)) dropDualInfeasibleRows(*kept);
  last_key_ = key;
  last_by_retry_ = by_retry && !a.elastic;
}

void RecedingHorizonSolver::elasticRetry(const planner::MultiHypothesisScene& scene, Attempt& a) {
  a.elastic_tried = true;
  solveElastic(scene, a, nullptr);
}

bool RecedingHorizonSolver::solveElastic(const planner::MultiHypothesisScene& scene, Attempt& a,
                                         const planner::WarmStart* warm) {
  planner::MultiHypothesisScene soft = scene;
  soft.elastic_weight = protocol_.elastic_weight;
  const char* what = warm ? "elastic game (warm)" : "elastic retry";
  try {
    auto game = planner::buildGame(soft);
    // Cold, it starts from the hard solve's returned iterate (its best), with slacks that make
    // the soft rows hold: usually close to the elastic plan; a cold start from the builder's
    // guess spent the LQ-solve cap in 8-player scenes (curved road seed 1, 2026-12-23). Where
    // that iterate breaks a lane-change replica's terminal lateral equality (a hard row: the
    // hard solve stopped before its first full step from a coasting guess) and neither concept
    // gives a usable result from it, it starts once more from the guess in which the
    // lane-change replicas already change lane (MultiHypothesisScene::lane_change_guess): on a
    // recorded highway episode at prior 0.99, 4 scenes without a plan -> 0. (From that guess
    // first, one of the recorded no-plan scenes of tests/sim/data lost its plan.)
    // A warm start whose solves give no usable result and whose best iterate breaks that
    // equality gets the same second start before the hard solves: on the robustness study at
    // c68c934, 540 replans (17 % of the planner's time) went warm elastic, hard, elastic from the
    // hard iterate, each capped, before the guess gave their plan.
    const auto breaksLaneChange = [&](const planner::SolveResult& r) {
      const planner::Index wc = r.verdict.worst_constraint;
      return !scene.lane_change_guess && !a.guess_tried && !r.verdict.primal_feasible && wc >= 0 &&
             static_cast<size_t>(wc) < game.constraint_kinds.size() &&
             game.constraint_kinds[static_cast<size_t>(wc)] == "terminal_lateral";
    };
    const bool hard_breaks = !warm && breaksLaneChange(a.result);
    planner::SolveStats spent;  // of the solves not taken
    std::string failed;
    planner::SolveResult results[2];
    for (int start = 0; start < 2; ++start) {
      if (start == 1) {
        if (!(warm ? breaksLaneChange(results[0]) : hard_breaks)) break;
        soft.lane_change_guess = true;
        game = planner::buildGame(soft);
      } else if (!warm) {
        planner::startFrom(game.problem, game.soft_rows, a.result.xs, a.result.us);
      }
      const bool from_guess = start == 1;
      if (from_guess) a.guess_tried = true;
      const int n = elasticSolves(game.problem, from_guess ? nullptr : warm, results, a);
      if (n == 0) return false;  // the warm start is of the old shape: the hard solves follow
      for (int k = 0; k < n; ++k) {
        const planner::SolverOptions* o = k == 0 ? &protocol_.first : &*protocol_.retry;
        planner::SolveResult& r = results[k];
        if (!usable(r)) {
          addStats(spent, r.stats);
          failed += (failed.empty() ? "" : ", then ") + std::string(planner::to_string(r.status)) +
                    (from_guess ? " from the lane-change guess" : "");
          continue;
        }
        addStats(r.stats, spent);
        if (!warm) addStats(r.stats, a.result.stats);
        std::string how;
        if (o != &protocol_.first || from_guess)
          how = std::string(" (") + (from_guess ? "from the lane-change guess" : "") +
                (from_guess && o != &protocol_.first ? ", " : "") +
                (o != &protocol_.first
                     ? "under " + std::string(planner::to_string(o->stage_equilibrium))
                     : std::string()) +
                " after " + failed + ")";
        r.message =
            (warm ? std::string(from_guess ? "elastic game"
                                           : "elastic game, warm from the last elastic plan")
                  : "elastic retry after " + std::string(planner::to_string(a.result.status))) +
            how + (r.message.empty() ? "" : ": " + r.message);
        a.result = std::move(r);
        a.elastic = true;
        a.warm = warm && !from_guess;
        return true;
      }
    }
    // The hard result stands.
    a.result.message += std::string(a.result.message.empty() ? "" : "; ") + what +
                        " not taken: " + failed + " without a feasible plan";
    if (warm) a.result.stats = spent;  // the hard solves add theirs
  } catch (const std::exception& ex) {
    elastic_solver_.reset();  // the hard result stands; say why the retry did not
    elastic_second_.reset();
    a.result.message +=
        std::string(a.result.message.empty() ? "" : "; ") + what + " failed: " + ex.what();
  }
  return false;
}

int RecedingHorizonSolver::elasticSolves(const planner::GameProblem& p,
                                         const planner::WarmStart* warm,
                                         planner::SolveResult (&r)[2], Attempt& a) {
  // Solves under `o` into `res`; false: the warm start is of another shape. A cached solver of
  // another shape is built again first.
  auto run = [&](std::unique_ptr<planner::GameSolver>& solver, const planner::SolverOptions& o,
                 planner::SolveResult& res, const planner::SolveControl* control) {
    for (int build = 0;; ++build) {
      try {
        if (!solver) solver = std::make_unique<planner::GameSolver>(p, o);
        solver->set_options(o);
        solver->solve(p, res, warm ? *warm : planner::WarmStart{}, control);
        return true;
      } catch (const planner::InvalidProblem&) {
        solver.reset();
        if (build == 0) continue;
        if (warm) return false;
        throw;
      }
    }
  };
  if (!protocol_.retry || protocol_.threads < 2) {
    if (!run(elastic_solver_, protocol_.first, r[0], nullptr)) return 0;
    if (!protocol_.retry || usable(r[0])) return 1;
    return run(elastic_second_, *protocol_.retry, r[1], nullptr) ? 2 : 0;
  }
  planner::SolveControl second_cap;
  bool second_fits = true;
  std::exception_ptr second_error;  // rethrown only if the second result is needed
  if (!worker_) worker_ = std::make_unique<SolveWorker>();
  worker_->start([&] {
    try {
      second_fits = run(elastic_second_, *protocol_.retry, r[1], &second_cap);
    } catch (...) {
      second_error = std::current_exception();
    }
  });
  bool first_fits = false;
  try {
    first_fits = run(elastic_solver_, protocol_.first, r[0], nullptr);
  } catch (...) {
    second_cap.lower_to(0);
    worker_->wait();
    throw;
  }
  const bool first_usable = first_fits && usable(r[0]);
  if (!first_fits || first_usable) second_cap.lower_to(0);
  worker_->wait();
  if (!first_fits) return 0;
  if (first_usable) {
    if (!second_error) a.other_lq_solves += r[1].stats.lq_solves;  // stopped
    return 1;
  }
  if (second_error) std::rethrow_exception(second_error);
  return second_fits ? 2 : 0;
}

}  // namespace mhgame::sim
