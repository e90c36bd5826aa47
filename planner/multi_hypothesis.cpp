// The multi-hypothesis game builder (paper section III-B): replicas, politeness-weighted ego
// cost, constraint ownership.
#include "planner/multi_hypothesis.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <set>

namespace mhgame::planner {

const char* to_string(Component c) {
  switch (c) {
    case Component::kPLat:
      return "p_lat";
    case Component::kPLong:
      return "p_long";
    case Component::kVLat:
      return "v_lat";
    case Component::kVLong:
      return "v_long";
    case Component::kALat:
      return "a_lat";
    case Component::kALong:
      return "a_long";
  }
  return "?";
}

std::pair<Index, bool> componentIndex(Component c) {
  switch (c) {
    case Component::kPLat:
      return {DoubleIntegrator::kLat, false};
    case Component::kPLong:
      return {DoubleIntegrator::kLong, false};
    case Component::kVLat:
      return {DoubleIntegrator::kVLat, false};
    case Component::kVLong:
      return {DoubleIntegrator::kVLong, false};
    case Component::kALat:
      return {0, true};
    case Component::kALong:
      return {1, true};
  }
  return {0, false};
}

namespace {

[[noreturn]] void fail(const std::string& msg) {
  throw InvalidProblem("scene: " + msg);
}

// An agent's own data: finite state and weights, speed steps within the horizon.
void checkAgent(const AgentSpec& a, const std::string& who, int knots) {
  int prev = 0;
  for (const auto& st : a.speed_steps) {
    if (!std::isfinite(st.target)) fail(who + ": non-finite speed_steps target");
    if (st.from_stage <= prev || st.from_stage >= knots)
      fail(who + ": speed_steps stages must increase strictly within 1 .. " +
           std::to_string(knots - 1) + " (got " + std::to_string(st.from_stage) + ")");
    prev = st.from_stage;
  }
  for (double v : a.state)
    if (!std::isfinite(v)) fail(who + ": non-finite initial state");
  for (double w : a.control_weights)
    if (!(w > 0) || !std::isfinite(w)) fail(who + ": control weights must be finite and > 0");
  if (!std::isfinite(a.speed_weight) || a.speed_weight < 0 || !std::isfinite(a.lane_weight) ||
      a.lane_weight < 0)
    fail(who + ": cost weights must be finite and >= 0");
}

// The agent's own running cost (control, speed tracking, lane tracking) on its joint blocks.
PlayerCost ownCost(const AgentSpec& a, Index x_off, Index u_off) {
  PlayerCost c;
  Matrix R = Matrix::Zero(2, 2);
  R(0, 0) = a.control_weights[0];
  R(1, 1) = a.control_weights[1];
  c.add_running(1.0, make_control_cost(u_off, R));
  if (a.speed_weight > 0) {
    // One term per stage range of a constant target (the last range runs to the end).
    const Index v = x_off + DoubleIntegrator::kVLong;
    Index from = 0;
    double target = a.speed_target;
    for (const auto& st : a.speed_steps) {
      c.add_running(a.speed_weight, make_speed_tracking(v, target), from, st.from_stage);
      from = st.from_stage;
      target = st.target;
    }
    c.add_running(a.speed_weight, make_speed_tracking(v, target), from);
  }
  if (a.lane_weight > 0)
    c.add_running(a.lane_weight, make_lane_tracking(x_off + DoubleIntegrator::kLat, a.lane_center),
                  a.lane_from_stage);
  return c;
}

// The cold-start guess when some agent follows a leader: every agent coasts (zero controls),
// except that an agent with following constraints brakes, stage by stage, as little as it can
// while (1) each following row holds at the next knot and (2) braking from there at half its
// strongest deceleration (kGuessBrakeShare of its a_long lower bound; kGuessBrake without one)
// until it matches the leader's speed keeps the row at the knot where the speeds match (leaders
// first: an agent's leader moves before it). It brakes no harder than its a_long lower bound
// and not below its v_long lower bound. A coasting guess runs the follower into its leader:
// the unconstrained step from it violates the following rows at most knots, and the active set
// starts in phase 1 with all of them.
constexpr double kGuessBrakeShare = 0.5;
constexpr double kGuessBrake = 3.0;  // m/s^2

void followingGuess(const std::vector<const AgentSpec*>& specs,
                    const std::map<std::string, Index>& index_of, const MultiHypothesisScene& scene,
                    GameProblem& prob) {
  const Index n = static_cast<Index>(specs.size());
  bool any = false;
  for (const AgentSpec* s : specs) any = any || !s->follow.empty();
  if (!any) return;
  // Followers after the agents they follow (a chain is ordered; a cycle keeps index order).
  std::vector<Index> order;
  std::vector<int> mark(static_cast<size_t>(n), 0);  // 0 new, 1 visiting, 2 placed
  auto place = [&](Index a, auto&& self) -> void {
    if (mark[static_cast<size_t>(a)] != 0) return;
    mark[static_cast<size_t>(a)] = 1;
    for (const auto& f : specs[static_cast<size_t>(a)]->follow) {
      auto it = index_of.find(f.leader);
      if (it != index_of.end()) self(it->second, self);
    }
    mark[static_cast<size_t>(a)] = 2;
    order.push_back(a);
  };
  for (Index a = 0; a < n; ++a) place(a, place);

  // Per follower, once: its bounds, its brake and its leaders' state offsets.
  struct Follower {
    double a_lo = -std::numeric_limits<double>::infinity();
    double v_lo = -std::numeric_limits<double>::infinity();
    double brake = kGuessBrake;
    std::vector<Index> leader_offset;  // per following constraint
  };
  std::vector<Follower> followers(static_cast<size_t>(n));
  for (Index a = 0; a < n; ++a) {
    const AgentSpec& s = *specs[static_cast<size_t>(a)];
    Follower& fo = followers[static_cast<size_t>(a)];
    for (const auto& b : s.bounds) {
      if (b.component == Component::kALong) fo.a_lo = std::max(fo.a_lo, b.lo);
      if (b.component == Component::kVLong) fo.v_lo = std::max(fo.v_lo, b.lo);
    }
    if (std::isfinite(fo.a_lo) && fo.a_lo < 0) fo.brake = -kGuessBrakeShare * fo.a_lo;
    for (const auto& f : s.follow)
      fo.leader_offset.push_back(prob.dynamics.state_offset(index_of.at(f.leader)));
  }

  const DoubleIntegrator di(scene.integrator);
  const Index T = scene.knots;
  const double dt = scene.dt;
  InitialGuess& guess = prob.guess;
  guess.kind = InitialGuess::Kind::Trajectory;
  guess.xs.assign(static_cast<size_t>(T + 1), prob.x0);
  guess.us.assign(static_cast<size_t>(T), Vector::Zero(prob.dynamics.control_dim()));
  Vector xa(4), xn(4), u(2);
  for (Index t = 0; t < T; ++t) {
    const auto ts = static_cast<size_t>(t);
    const Vector& x = guess.xs[ts];
    Vector& next = guess.xs[ts + 1];
    for (Index a : order) {
      const AgentSpec& s = *specs[static_cast<size_t>(a)];
      const Index xo = prob.dynamics.state_offset(a), uo = prob.dynamics.control_offset(a);
      xa = x.segment(xo, 4);
      u.setZero();
      if (!s.follow.empty()) {
        const Follower& fo = followers[static_cast<size_t>(a)];
        const double a_lo = fo.a_lo, v_lo = fo.v_lo, brake = fo.brake;
        auto keeps = [&](double ul) {  // conditions (1) and (2) with u_long = ul
          u(1) = ul;
          di.step(xa, u, dt, xn);
          const double p = xn(DoubleIntegrator::kLong), v = xn(DoubleIntegrator::kVLong);
          for (size_t j = 0; j < s.follow.size(); ++j) {
            const auto& f = s.follow[j];
            const Index lo = fo.leader_offset[j];
            const double pl = next(lo + DoubleIntegrator::kLong);
            const double vl = next(lo + DoubleIntegrator::kVLong);
            auto req = [&](Index k) {
              k = std::min(k, T);
              return f.relaxed.empty() ? f.gap : std::min(f.gap, f.relaxed[static_cast<size_t>(k)]);
            };
            if (pl - p - f.headway * v < req(t + 1)) return false;
            if (v > vl) {
              const double tau = (v - vl) / brake;
              const double closing = (v - vl) * (v - vl) / (2.0 * brake);
              const auto k_end = t + 1 + static_cast<Index>(std::ceil(tau / dt));
              if (pl - p - closing - f.headway * vl < req(k_end)) return false;
            }
          }
          return true;
        };
        double u_lo = std::isfinite(a_lo) ? std::min(a_lo, 0.0) : -10.0 * brake;
        if (std::isfinite(v_lo) && xa(DoubleIntegrator::kVLong) + dt * u_lo < v_lo)
          u_lo = std::min(0.0, (v_lo - xa(DoubleIntegrator::kVLong)) / dt);
        double ul = 0.0;
        if (!keeps(0.0)) {
          if (!keeps(u_lo)) {
            ul = u_lo;
          } else {  // the largest u_long in [u_lo, 0] that keeps them (monotone in u_long)
            double lo = u_lo, hi = 0.0;
            for (int it = 0; it < 40; ++it) {
              const double mid = 0.5 * (lo + hi);
              (keeps(mid) ? lo : hi) = mid;
            }
            ul = lo;
          }
        }
        u(1) = ul;
      }
      di.step(xa, u, dt, xn);
      next.segment(xo, 4) = xn;
      guess.us[ts].segment(uo, 2) = u;
    }
  }
}

// The cold-start guess of an agent with a terminal lateral equality (a lane-change replica):
// the least-energy lateral accelerations that take it from its start to that lateral position
// at zero lateral speed by knot T, added to its guess controls (coasting, or followingGuess's
// braking, which are longitudinal), and its states rolled out again. The guess then meets the
// equality: a coasting one breaks it by the lane width, so a solve capped before its first
// full step returned a plan that broke it, and the elastic game (planner/elastic.hpp), whose
// soft rows hold from any start, did not start primal feasible. An agent whose dynamics is not
// linear, or whose lateral speed the dynamics leaves uncontrolled, keeps its guess.
void laneChangeGuess(const std::vector<const AgentSpec*>& specs, GameProblem& prob) {
  bool any = false;
  for (const AgentSpec* s : specs) any = any || s->terminal_lateral.has_value();
  if (!any || prob.guess.kind == InitialGuess::Kind::RolloutState) return;
  const Index T = prob.horizon;
  const double dt = prob.dt;
  InitialGuess& guess = prob.guess;
  if (guess.kind == InitialGuess::Kind::None) {  // zero controls rolled out from x0
    guess.kind = InitialGuess::Kind::Trajectory;
    guess.xs.assign(static_cast<size_t>(T + 1), prob.x0);
    guess.us.assign(static_cast<size_t>(T), Vector::Zero(prob.dynamics.control_dim()));
    for (Index t = 0; t < T; ++t)
      prob.dynamics.step(guess.xs[static_cast<size_t>(t)], guess.us[static_cast<size_t>(t)], dt,
                         guess.xs[static_cast<size_t>(t + 1)]);
  }
  const Index k_lat = componentIndex(Component::kALat).first;
  for (Index a = 0; a < static_cast<Index>(specs.size()); ++a) {
    if (!specs[static_cast<size_t>(a)]->terminal_lateral) continue;
    const AgentDynamics& f = prob.dynamics.agent_ref(a);
    if (!f.is_linear()) continue;
    const Index xo = prob.dynamics.state_offset(a), uo = prob.dynamics.control_offset(a);
    const Index nx = f.state_dim(), nu = f.control_dim();
    Vector x = guess.xs[0].segment(xo, nx), xn(nx);
    for (Index t = 0; t < T; ++t) {  // where the guess's own controls take it
      f.step(x, guess.us[static_cast<size_t>(t)].segment(uo, nu), dt, xn);
      x = xn;
    }
    const Eigen::Vector2d r =
        Eigen::Vector2d(*specs[static_cast<size_t>(a)]->terminal_lateral, 0.0) -
        Eigen::Vector2d(x(DoubleIntegrator::kLat), x(DoubleIntegrator::kVLat));
    // G.col(t): (p_lat, v_lat) at knot T per unit lateral control at stage t. The dynamics do
    // not depend on time, so that is the response k = T - t steps after a unit control at stage
    // 0 (from rest, less the response without it: an affine step stays exact).
    Eigen::Matrix<double, 2, Eigen::Dynamic> G(2, T);
    Vector xi = Vector::Zero(nx), xr = Vector::Zero(nx), ui = Vector::Zero(nu);
    const Vector u0 = Vector::Zero(nu);
    ui(k_lat) = 1.0;
    for (Index k = 1; k <= T; ++k) {
      f.step(xi, k == 1 ? ui : u0, dt, xn);
      xi = xn;
      f.step(xr, u0, dt, xn);
      xr = xn;
      G.col(T - k) << xi(DoubleIntegrator::kLat) - xr(DoubleIntegrator::kLat),
          xi(DoubleIntegrator::kVLat) - xr(DoubleIntegrator::kVLat);
    }
    const Eigen::Matrix2d M = G * G.transpose();  // symmetric positive semi-definite
    const double det = M(0, 0) * M(1, 1) - M(0, 1) * M(1, 0);
    if (!(det > 1e-12 * M.squaredNorm())) continue;  // lateral speed not controlled
    const Eigen::Vector2d y((M(1, 1) * r(0) - M(0, 1) * r(1)) / det,
                            (-M(1, 0) * r(0) + M(0, 0) * r(1)) / det);
    const Vector du = G.transpose() * y;
    x = guess.xs[0].segment(xo, nx);
    for (Index t = 0; t < T; ++t) {
      Vector& ut = guess.us[static_cast<size_t>(t)];
      ut(uo + k_lat) += du(t);
      f.step(x, ut.segment(uo, nu), dt, xn);
      x = xn;
      guess.xs[static_cast<size_t>(t + 1)].segment(xo, nx) = x;
    }
  }
}

// What the steps of buildGame share: the scene, the game being built, every agent's spec (the
// ego first, then the others in order) and the agents' indices by name.
struct GameBuild {
  const MultiHypothesisScene& scene;
  MultiHypothesisGame& g;
  std::vector<const AgentSpec*> specs;
  std::map<std::string, Index> index_of;
  std::vector<Index> slacks;  // [agent] slack controls of its agent (empty: none)
  std::vector<Index> soft;    // constraints that elastic_weight > 0 softens

  // Appends c to the problem; `soft`: one of the rows a start state can violate.
  void add(Constraint c, bool soft_row) {
    if (soft_row) soft.push_back(static_cast<Index>(g.problem.constraints.size()));
    g.problem.constraints.push_back(std::move(c));
  }

  GameProblem& prob() { return g.problem; }
  const AgentSpec& spec(Index a) const { return *specs[static_cast<size_t>(a)]; }
  std::string who(Index a) const { return "agent '" + g.agent_names[static_cast<size_t>(a)] + "'"; }
};

void checkScene(const MultiHypothesisScene& scene) {
  if (scene.knots < 1) fail("the horizon needs at least one stage (knots >= 1)");
  if (!(scene.dt > 0) || !std::isfinite(scene.dt)) fail("dt must be finite and > 0");
  if (!(scene.collision_distance > 0)) fail("collision_distance must be > 0");
  if (!(scene.collision_recovery_s >= 0) || !std::isfinite(scene.collision_recovery_s))
    fail("collision_recovery_s must be finite and >= 0 (0: off)");
  if (!(scene.elastic_weight >= 0) || !std::isfinite(scene.elastic_weight))
    fail("elastic_weight must be finite and >= 0 (0: hard constraints)");
}

// The agents: the ego (weight 1), then each other agent with its weight in the ego's cost
// (explicit politeness, else the odds p/(1-p) of its hypothesis, else 0). Checks the
// probabilities (inside (0, 1), at most 1 per car), the names and each agent's own data.
void addAgents(GameBuild& b) {
  const MultiHypothesisScene& scene = b.scene;
  b.specs.push_back(&scene.ego);
  b.g.agent_names.push_back("ego");
  b.g.politeness.push_back(1.0);
  std::map<std::string, double> p_sum;
  for (const auto& o : scene.others) {
    if (o.p && !(*o.p > 0.0 && *o.p < 1.0))
      fail("agent '" + o.agent + "': probability " + std::to_string(*o.p) +
           " is not strictly inside (0, 1)");
    if (o.p) p_sum[o.car] += *o.p;
    const double w = o.politenessWeight();
    if (!std::isfinite(w) || w < 0) fail("agent '" + o.agent + "': politeness must be >= 0");
    b.specs.push_back(&o.spec);
    b.g.agent_names.push_back(o.agent);
    b.g.politeness.push_back(w);
  }
  for (const auto& [car, sum] : p_sum)
    if (sum > 1.0 + 1e-12)
      fail("the probabilities of car '" + car + "' sum to " + std::to_string(sum) + " > 1");
  for (size_t a = 0; a < b.g.agent_names.size(); ++a) {
    if (!b.index_of.emplace(b.g.agent_names[a], static_cast<Index>(a)).second)
      fail("duplicate agent name '" + b.g.agent_names[a] + "'");
    checkAgent(*b.specs[a], "agent '" + b.g.agent_names[a] + "'", scene.knots);
  }
}

// One double integrator per agent; the initial state and, when some agent has a guess_state,
// the initial guess (a rollout from the guess states, the others' initial states elsewhere).
void setDynamicsAndStart(GameBuild& b) {
  const Index n = static_cast<Index>(b.specs.size());
  const auto di = std::make_shared<DoubleIntegrator>(b.scene.integrator);
  std::vector<std::shared_ptr<const AgentDynamics>> agents(static_cast<size_t>(n), di);
  for (size_t a = 0; a < b.slacks.size(); ++a)
    if (b.slacks[a] > 0) agents[a] = std::make_shared<SlackedAgent>(di, b.slacks[a]);
  GameProblem& prob = b.prob();
  prob.dynamics = JointDynamics(agents);
  prob.horizon = b.scene.knots;
  prob.dt = b.scene.dt;
  prob.x0 = Vector::Zero(prob.dynamics.state_dim());
  Vector guess = Vector::Zero(prob.dynamics.state_dim());
  bool any_guess = false;
  for (Index a = 0; a < n; ++a) {
    const AgentSpec& s = b.spec(a);
    const Index xo = prob.dynamics.state_offset(a);
    for (int k = 0; k < 4; ++k) {
      prob.x0(xo + k) = s.state[static_cast<size_t>(k)];
      guess(xo + k) = s.guess_state ? (*s.guess_state)[static_cast<size_t>(k)]
                                    : s.state[static_cast<size_t>(k)];
    }
    any_guess = any_guess || s.guess_state.has_value();
  }
  if (any_guess) {
    prob.guess.kind = InitialGuess::Kind::RolloutState;
    prob.guess.state = guess;
  }
}

// Players: agent a is player a with its own running cost; the ego's adds w * (the other
// agent's running cost) for every other agent of weight w > 0, paper eq. 9.
void addPlayers(GameBuild& b) {
  GameProblem& prob = b.prob();
  const Index n = static_cast<Index>(b.specs.size());
  std::vector<PlayerCost> own(static_cast<size_t>(n));
  for (Index a = 0; a < n; ++a)
    own[static_cast<size_t>(a)] =
        ownCost(b.spec(a), prob.dynamics.state_offset(a), prob.dynamics.control_offset(a));
  const std::vector<double>& w = b.g.politeness;
  for (Index a = 0; a < n; ++a) {
    Player pl;
    pl.name = b.g.agent_names[static_cast<size_t>(a)];
    pl.agent = a;
    pl.cost = own[static_cast<size_t>(a)];
    if (a == 0)
      for (Index o = 1; o < n; ++o)
        if (w[static_cast<size_t>(o)] > 0)
          pl.cost.add_scaled(own[static_cast<size_t>(o)], w[static_cast<size_t>(o)], false);
    prob.players.push_back(std::move(pl));
  }
}

// An inequality owned by `owner` at knots 1..T (knot 0 is the given initial state).
Constraint stateInequality(Index owner, std::shared_ptr<const ConstraintFunction> f) {
  Constraint c;
  c.function = std::move(f);
  c.owner = owner;
  c.kind = ConstraintKind::Inequality;
  c.first_knot = 1;
  c.last_knot = -1;  // through the terminal knot
  return c;
}

// scene.collision_recovery_s: the relaxation of a collision constraint c between owner and
// other by what knot 1 cannot avoid, shrinking linearly to zero. With zero accelerations the
// relative position moves by dt v_rel (v_rel: the initial relative velocity) under both
// integrators. The distance of the closest circles is 1-Lipschitz, so g(x_1) >= g(x_0) - dt
// |v_rel|. The hull's distance (to a segment) is also convex, so g(x_1) >= g(x_0) + dt grad g .
// v_rel: a car passing alongside (v_rel along the segment) gets no slack. The Lipschitz bound
// gave it dt |v_rel| less the clearance whenever it was that close, so a plan could start by
// closing in, and replan after replan the ego did (0.5 m per 0.2 s beside a car 3 m/s faster,
// into a collision, in a lanedrop run of 2026-12-20).
void relaxCollisionStart(const GameBuild& b, Index owner, Index other, bool hull, Constraint& c) {
  const MultiHypothesisScene& scene = b.scene;
  const GameProblem& prob = b.g.problem;
  const AgentSpec& sa = b.spec(owner);
  const AgentSpec& sb = b.spec(other);
  const Vector u0 = Vector::Zero(prob.dynamics.control_dim());
  const double g0 = c.function->value(prob.x0, u0);
  const double vl = sa.state[DoubleIntegrator::kVLat] - sb.state[DoubleIntegrator::kVLat];
  const double vs = sa.state[DoubleIntegrator::kVLong] - sb.state[DoubleIntegrator::kVLong];
  double drop = scene.dt * std::hypot(vl, vs);  // the most g can fall by knot 1
  if (hull) {
    Vector gx = Vector::Zero(prob.dynamics.state_dim());
    Vector gu = Vector::Zero(prob.dynamics.control_dim());
    c.function->gradient(prob.x0, u0, gx, gu);
    const double rate = gx[prob.dynamics.position_index(owner, 0)] * vl +
                        gx[prob.dynamics.position_index(owner, 1)] * vs;
    drop = std::max(0.0, -scene.dt * rate);
  }
  const double e1 = std::max(0.0, -(g0 - drop));
  if (e1 > 0.0) {
    c.knot_offset.assign(static_cast<size_t>(scene.knots + 1), 0.0);
    for (Index t = 1; t <= scene.knots; ++t)
      c.knot_offset[static_cast<size_t>(t)] =
          e1 *
          std::max(0.0, 1.0 - static_cast<double>(t - 1) * scene.dt / scene.collision_recovery_s);
  }
}

// One constraint per pair of agents, owned by the avoiding one: the distance of their closest
// pair of circles (see CollisionAvoidance). An agent without circles is one circle at its
// centre and the pair's distance is the scene's collision_distance.
void addCollision(GameBuild& b, Index owner, Index other) {
  const MultiHypothesisScene& scene = b.scene;
  GameProblem& prob = b.prob();
  const AgentSpec& sa = b.spec(owner);
  const AgentSpec& sb = b.spec(other);
  const bool circles = !sa.circle_offsets.empty() && !sb.circle_offsets.empty();
  const std::vector<double> zero{0.0};
  const auto& oa = circles ? sa.circle_offsets : zero;
  const auto& ob = circles ? sb.circle_offsets : zero;
  const double dist = circles ? sa.circle_radius + sb.circle_radius : scene.collision_distance;
  std::vector<CollisionAvoidance::Offset> offsets;
  for (double a_off : oa)
    for (double b_off : ob) {
      const CollisionAvoidance::Offset o{0.0, a_off - b_off};
      if (std::find(offsets.begin(), offsets.end(), o) == offsets.end()) offsets.push_back(o);
    }
  Constraint c = stateInequality(
      owner, std::make_shared<CollisionAvoidance>(
                 prob.dynamics.position_index(owner, 0), prob.dynamics.position_index(owner, 1),
                 prob.dynamics.position_index(other, 0), prob.dynamics.position_index(other, 1),
                 dist, std::move(offsets), circles && scene.collision_hull));
  if (scene.collision_recovery_s > 0)
    relaxCollisionStart(b, owner, other, circles && scene.collision_hull, c);
  b.g.collisions.push_back({static_cast<Index>(prob.constraints.size()), owner, other});
  b.add(std::move(c), true);
}

// Agent a's collision constraints: with the ego (a replica that avoids_ego), then with each
// agent it avoids; a pair at most once.
void addCollisions(GameBuild& b, Index a, std::set<std::pair<Index, Index>>& pairs) {
  if (a > 0 && b.scene.others[static_cast<size_t>(a - 1)].avoids_ego && pairs.insert({a, 0}).second)
    addCollision(b, a, 0);
  for (const auto& name : b.spec(a).avoid) {
    auto it = b.index_of.find(name);
    if (it == b.index_of.end()) fail(b.who(a) + " avoids unknown agent '" + name + "'");
    if (it->second == a) fail("agent '" + name + "' cannot avoid itself");
    if (pairs.insert({a, it->second}).second) addCollision(b, a, it->second);
  }
}

// Agent a's following constraints: p_long(leader) - p_long(a) - headway v_long(a) >= gap,
// relaxed knot by knot to min(gap, relaxed[t]).
void addFollowing(GameBuild& b, Index a) {
  GameProblem& prob = b.prob();
  const Index xo = prob.dynamics.state_offset(a);
  const Index knots = b.scene.knots;
  for (const auto& f : b.spec(a).follow) {
    auto it = b.index_of.find(f.leader);
    if (it == b.index_of.end() || it->second == a)
      fail(b.who(a) + " follows unknown agent '" + f.leader + "'");
    if (!std::isfinite(f.gap) || !(f.headway >= 0) || !std::isfinite(f.headway))
      fail("follow gap must be finite and headway finite and >= 0");
    Constraint c = stateInequality(
        a, std::make_shared<LinearStateCombination>(
               std::vector<std::pair<Index, double>>{
                   {prob.dynamics.state_offset(it->second) + DoubleIntegrator::kLong, 1.0},
                   {xo + DoubleIntegrator::kLong, -1.0},
                   {xo + DoubleIntegrator::kVLong, -f.headway}},
               -f.gap));
    if (!f.relaxed.empty()) {
      if (static_cast<Index>(f.relaxed.size()) != knots + 1)
        fail("follow relaxation of '" + b.g.agent_names[static_cast<size_t>(a)] + "' has " +
             std::to_string(f.relaxed.size()) + " entries, the horizon needs " +
             std::to_string(knots + 1));
      c.knot_offset.assign(static_cast<size_t>(knots + 1), 0.0);
      for (Index t = 0; t <= knots; ++t) {
        const double r = f.relaxed[static_cast<size_t>(t)];
        if (!std::isfinite(r)) fail("follow relaxation entries must be finite");
        c.knot_offset[static_cast<size_t>(t)] = f.gap - std::min(f.gap, r);
      }
    }
    b.add(std::move(c), true);
  }
}

// Agent a's lane end (AgentSpec::LaneEnd), a lateral bound loosened by slope * (s_end - s_t).
void addLaneEnd(GameBuild& b, Index a) {
  const AgentSpec& s = b.spec(a);
  if (!s.lane_end) return;
  const auto& le = *s.lane_end;
  if (!std::isfinite(le.s_end) || !std::isfinite(le.line) || (le.side != 1 && le.side != -1) ||
      !(le.slope >= 0) || !std::isfinite(le.slope))
    fail(b.who(a) +
         ": lane_end needs finite s_end and line, side +1 or -1 and a finite slope >= 0");
  const Index lat = b.prob().dynamics.state_offset(a) + DoubleIntegrator::kLat;
  Constraint c = stateInequality(
      a, le.side > 0 ? make_state_lower_bound(lat, le.line) : make_state_upper_bound(lat, le.line));
  const Index knots = b.scene.knots;
  c.knot_offset.assign(static_cast<size_t>(knots + 1), 0.0);
  for (Index t = 0; t <= knots; ++t) {
    const double s_t = s.state[DoubleIntegrator::kLong] +
                       s.state[DoubleIntegrator::kVLong] * static_cast<double>(t) * b.scene.dt;
    c.knot_offset[static_cast<size_t>(t)] = le.slope * std::max(0.0, le.s_end - s_t);
  }
  b.add(std::move(c), true);
}

// Agent a's terminal lateral equality p_lat(T) = value.
void addTerminalLateral(GameBuild& b, Index a) {
  const AgentSpec& s = b.spec(a);
  if (!s.terminal_lateral) return;
  Constraint c;
  c.function = make_state_equality(b.prob().dynamics.state_offset(a) + DoubleIntegrator::kLat,
                                   *s.terminal_lateral);
  c.owner = a;
  c.kind = ConstraintKind::Equality;
  c.first_knot = b.scene.knots;
  c.last_knot = b.scene.knots;
  b.prob().constraints.push_back(c);
}

// Agent a's component bounds: an equality at every stage when lo == hi, else an inequality per
// finite side; controls at stages 0..T-1, states at knots 1..T.
void addBounds(GameBuild& b, Index a) {
  GameProblem& prob = b.prob();
  const Index xo = prob.dynamics.state_offset(a), uo = prob.dynamics.control_offset(a);
  const Index knots = b.scene.knots;
  for (const auto& bound : b.spec(a).bounds) {
    const auto [k, is_control] = componentIndex(bound.component);
    if (!(bound.lo <= bound.hi)) fail(b.who(a) + ": bound lo > hi");
    Constraint c;
    c.owner = a;
    c.first_knot = is_control ? 0 : 1;
    c.last_knot = is_control ? knots - 1 : -1;
    if (bound.lo == bound.hi) {  // an equality at every stage
      c.kind = ConstraintKind::Equality;
      c.function = is_control ? make_control_lower_bound(uo + k, bound.lo)
                              : make_state_equality(xo + k, bound.lo);
      prob.constraints.push_back(c);
      continue;
    }
    c.kind = ConstraintKind::Inequality;
    for (int side = 0; side < 2; ++side) {
      const double v = side == 0 ? bound.lo : bound.hi;
      if (!std::isfinite(v)) continue;
      if (is_control)
        c.function =
            side == 0 ? make_control_lower_bound(uo + k, v) : make_control_upper_bound(uo + k, v);
      else
        c.function =
            side == 0 ? make_state_lower_bound(xo + k, v) : make_state_upper_bound(xo + k, v);
      b.add(c, !is_control);
    }
  }
}

// The game of paper section III-B in steps: the agents and their weights, dynamics and start,
// players and costs, then each agent's constraints on itself (collisions, following, lane end,
// terminal lateral, bounds, in this order), the cold-start guess.
// With `slacks` (per agent), the agents carry that many slack controls; `soft` receives the
// rows elastic_weight would soften.
MultiHypothesisGame build(const MultiHypothesisScene& scene, std::vector<Index> slacks,
                          std::vector<Index>& soft) {
  MultiHypothesisGame g;
  GameBuild b{scene, g, {}, {}, std::move(slacks), {}};
  addAgents(b);
  setDynamicsAndStart(b);
  addPlayers(b);
  std::set<std::pair<Index, Index>> pairs;
  GameProblem& prob = g.problem;
  // Each step's constraints get its kind.
  auto kinds = [&](const char* kind) { g.constraint_kinds.resize(prob.constraints.size(), kind); };
  for (Index a = 0; a < static_cast<Index>(b.specs.size()); ++a) {
    addCollisions(b, a, pairs);
    kinds("collision");
    addFollowing(b, a);
    kinds("following");
    addLaneEnd(b, a);
    kinds("lane_end");
    addTerminalLateral(b, a);
    kinds("terminal_lateral");
    addBounds(b, a);
    kinds("bound");
  }
  if (prob.guess.kind == InitialGuess::Kind::None && scene.follow_guess)
    followingGuess(b.specs, b.index_of, scene, prob);
  if (scene.lane_change_guess) laneChangeGuess(b.specs, prob);
  prob.validate();
  soft = std::move(b.soft);
  return g;
}

}  // namespace

// The hard game; with elastic_weight > 0 built again with one slack control per soft row of
// each agent (the first build counts them), whose rows are then softened (planner::soften).
MultiHypothesisGame buildGame(const MultiHypothesisScene& scene) {
  checkScene(scene);
  std::vector<Index> soft;
  MultiHypothesisGame hard = build(scene, {}, soft);
  if (scene.elastic_weight == 0.0) return hard;
  const GameProblem& hp = hard.problem;
  std::vector<Index> slacks(static_cast<size_t>(hp.num_players()), 0);
  for (Index c : soft) ++slacks[static_cast<size_t>(hp.constraints[static_cast<size_t>(c)].owner)];
  MultiHypothesisGame g = build(scene, slacks, soft);
  GameProblem& prob = g.problem;
  std::vector<Index> next(slacks.size(), 0);
  for (Index c : soft) {
    const Index owner = prob.constraints[static_cast<size_t>(c)].owner;
    const Index own = prob.dynamics.agent_control_dim(owner) - slacks[static_cast<size_t>(owner)];
    g.soft_rows.push_back(
        {c, prob.dynamics.control_offset(owner) + own + next[static_cast<size_t>(owner)]++});
  }
  soften(prob, g.soft_rows, {scene.elastic_weight});
  prob.validate();
  return g;
}

}  // namespace mhgame::planner
