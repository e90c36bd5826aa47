// Equality-constrained LQ feedback game: data, solution, the solver's construction and the
// solve / resolve entry points (see lq_game.hpp for the conventions). The solve itself:
//   lq_backward.cpp                 backward pass in stages, rollout (lq_products.*: products);
//   lq_constraint_preserving.cpp    the constraint-preserving stage system;
//   lq_recovery.cpp                 costates and multipliers.
#include "planner/lq_game.hpp"

#include <algorithm>
#include <cstring>
#include <stdexcept>

namespace mhgame::planner {

LqGame::LqGame(const LqGameDims& d) : dims(d) {
  const Index T = d.horizon, nx = d.nx, nu = d.nu, N = d.num_players();
  A.assign(static_cast<size_t>(T), Matrix::Zero(nx, nx));
  B.assign(static_cast<size_t>(T), Matrix::Zero(nx, nu));
  c.assign(static_cast<size_t>(T), Vector::Zero(nx));
  H.assign(static_cast<size_t>(N),
           std::vector<Matrix>(static_cast<size_t>(T), Matrix::Zero(nx + nu, nx + nu)));
  q.assign(static_cast<size_t>(N),
           std::vector<Vector>(static_cast<size_t>(T), Vector::Zero(nx + nu)));
  HT.assign(static_cast<size_t>(N), Matrix::Zero(nx, nx));
  qT.assign(static_cast<size_t>(N), Vector::Zero(nx));
  rows.resize(static_cast<size_t>(N));
  nrows.resize(static_cast<size_t>(N));
  for (Index i = 0; i < N; ++i) {
    rows[static_cast<size_t>(i)].assign(
        static_cast<size_t>(T + 1), Matrix::Zero(d.row_cap[static_cast<size_t>(i)], nx + nu + 1));
    nrows[static_cast<size_t>(i)].assign(static_cast<size_t>(T + 1), 0);
  }
  x0 = Vector::Zero(nx);
}

void LqGame::clear_rows() {
  for (auto& v : nrows) std::fill(v.begin(), v.end(), 0);
}

LqSolution::LqSolution(const LqGameDims& d) {
  const auto T = static_cast<size_t>(d.horizon);
  const auto N = static_cast<size_t>(d.num_players());
  K.assign(T, Matrix::Zero(d.nu, d.nx));
  k.assign(T, Vector::Zero(d.nu));
  x.assign(T + 1, Vector::Zero(d.nx));
  u.assign(T, Vector::Zero(d.nu));
  lambda.assign(N, std::vector<Vector>(T, Vector::Zero(d.nx)));
  mu.resize(N);
  for (size_t i = 0; i < N; ++i) mu[i] = Matrix::Zero(d.row_cap[i], d.horizon + 1);
  regularisation.assign(N, std::vector<double>(T, 0.0));
  recovered.assign(N, 0);
}

namespace {

void check_dims(const LqGameDims& d) {
  const Index N = d.num_players();
  if (static_cast<Index>(d.u_dim.size()) != N || static_cast<Index>(d.row_cap.size()) != N)
    throw InvalidProblem("LqGameDims: per-player vectors of different lengths");
  if (d.agents.empty()) return;
  Index xo = 0, uo = 0;
  for (const auto& a : d.agents) {
    if (a.x_off != xo || a.u_off != uo || a.x_dim < 0 || a.u_dim < 0)
      throw InvalidProblem("LqGameDims: agent blocks must partition x and u in order");
    xo += a.x_dim;
    uo += a.u_dim;
  }
  if (xo != d.nx || uo != d.nu)
    throw InvalidProblem("LqGameDims: agent blocks must partition x and u in order");
}

// The scratch of one solve, sized for the largest stage (no allocation while solving).
lq_detail::LqWorkspace make_workspace(const LqGameDims& d) {
  const Index T = d.horizon, nx = d.nx, nu = d.nu, N = d.num_players();
  Index cap_max = 0, mi_max = 0, nc_max = 0;
  lq_detail::LqWorkspace w;
  for (Index i = 0; i < N; ++i) {
    const auto s = static_cast<size_t>(i);
    cap_max = std::max(cap_max, d.row_cap[s]);
    mi_max = std::max(mi_max, d.u_dim[s]);
    nc_max = std::max(nc_max, d.row_cap[s] * (T + 1));
    w.F.push_back(Matrix::Zero(d.row_cap[s] + nx, nx + 1));
    w.M.push_back(Matrix::Zero(d.row_cap[s] + nx, nx + nu + 1));
    w.BiP.push_back(Matrix::Zero(d.u_dim[s], nx));
    w.Qu.push_back(Matrix::Zero(nu, nx + nu + 1));
    w.Nn.push_back(Matrix::Zero(d.u_dim[s], d.u_dim[s]));
    if (!d.agents.empty()) {
      w.PA.push_back(Matrix::Zero(nx, nx));
      w.PB.push_back(Matrix::Zero(nx, nu));
      w.G.push_back(Matrix::Zero(nu, nx));
      w.E.push_back(Matrix::Zero(nu, nu));
      w.v.push_back(Vector::Zero(nx));
    }
  }
  if (!d.agents.empty()) w.Btv = Vector::Zero(nu);
  const auto Ns = static_cast<size_t>(N);
  w.nF.assign(Ns, 0);
  w.nM.assign(Ns, 0);
  w.rank.assign(Ns, 0);
  w.nfree.assign(Ns, 0);
  w.local.assign(Ns, 0);
  w.S = Matrix::Zero(2 * nu, 2 * nu);
  w.R = Matrix::Zero(2 * nu, nx + 1);
  w.Hreg = Matrix::Zero(nx + nu, nx + nu);
  w.W1 = Matrix::Zero(nu, nx);
  w.Kt = Matrix::Zero(nx, nu);
  w.live.assign(static_cast<size_t>(nu), 0);
  w.Kc = Matrix::Zero(nu, nx);
  w.Ktc = Matrix::Zero(nx, nu);
  w.Ec = Matrix::Zero(nu, nu);
  w.pattern.assign(d.agents.size() * static_cast<size_t>(nu), 0);
  w.npattern.assign(d.agents.size(), 0);
  w.tmpnn = Matrix::Zero(nx, nx);
  w.Pnew = Matrix::Zero(nx, nx);
  w.pnew = Vector::Zero(nx);
  w.tmpn = Vector::Zero(nx);
  w.tmpn2 = Vector::Zero(nx);
  w.tmpu = Vector::Zero(nu);
  w.grad = Vector::Zero(nx + nu);
  w.gacc = Vector::Zero(nx + nu);
  w.ccl.assign(static_cast<size_t>(T), Vector::Zero(nx));
  w.BP = Matrix::Zero(nu, nx);
  w.Wcp = Matrix::Zero(nu, nu);
  w.Ycp = Matrix::Zero(nu, nu);
  w.WYcp = Matrix::Zero(nu, nu);
  w.Gcp = Matrix::Zero(nu, nu);
  w.Pcp = Matrix::Zero(nu, nu);
  w.Dcp = Matrix::Zero(nu, std::max<Index>(mi_max, 1));
  w.Wls = Matrix::Zero(std::max<Index>(T * mi_max, 1), nc_max + 1);
  w.Emu = Matrix::Zero(nx, std::max<Index>(nc_max, 1));
  w.Emu2 = w.Emu;
  w.Gx = Matrix::Zero(nx, std::max<Index>(T, 1));
  w.BtE = Matrix::Zero(nu, std::max<Index>(nc_max, 1));
  w.a = Vector::Zero(nx);
  w.a2 = Vector::Zero(nx);
  w.btv = Vector::Zero(nu);
  w.col_knot.assign(static_cast<size_t>(nc_max + 1), 0);
  w.col_row.assign(static_cast<size_t>(nc_max + 1), 0);
  const Index work = std::max(
      {cap_max + nx, T * mi_max + 1, (nx + nu) * (nx + nu), nc_max + 1, mi_max * mi_max * 4});
  // householder_reduce needs rows + candidates doubles and twice the candidates as indices.
  w.work.assign(static_cast<size_t>(2 * work + 16), 0.0);
  w.iwork.assign(
      static_cast<size_t>(std::max({4 * nu + 2 * nx, 2 * (nc_max + 1), 2 * (nx + nu + 1)}) + 16),
      0);
  return w;
}

// Every stage's value functions, policies and rows (a compressed constraint-to-go has at most
// nx rows), empty (low = T + 1).
lq_detail::LqResolveCache make_cache(const LqGameDims& d) {
  const Index T = d.horizon, nx = d.nx, nu = d.nu, N = d.num_players();
  const auto T1 = static_cast<size_t>(T + 1), Ts = static_cast<size_t>(T);
  const auto Ns = static_cast<size_t>(N);
  lq_detail::LqResolveCache c;
  c.P.assign(Ns, std::vector<Matrix>(T1, Matrix::Zero(nx, nx)));
  c.p.assign(Ns, std::vector<Vector>(T1, Vector::Zero(nx)));
  c.F.assign(Ns, std::vector<Matrix>(T1, Matrix::Zero(nx, nx + 1)));
  c.nF.assign(Ns, std::vector<Index>(T1, 0));
  c.K.assign(Ts, Matrix::Zero(nu, nx));
  c.k.assign(Ts, Vector::Zero(nu));
  c.ratio.assign(Ts, 1.0);
  c.reg.assign(Ns, std::vector<double>(Ts, 0.0));
  c.rows.resize(Ns);
  c.nrows.resize(Ns);
  for (size_t i = 0; i < Ns; ++i) {
    c.rows[i].assign(T1, Matrix::Zero(d.row_cap[i], nx + nu + 1));
    c.nrows[i].assign(T1, 0);
  }
  c.low = T + 1;
  c.Acl.assign(Ts, Matrix::Zero(nx, nx));
  auto& h = c.hessians;
  h.cols.assign(Ns, std::vector<Index>(static_cast<size_t>(std::max<Index>(T, 1) * (nx + nu)), 0));
  h.ncols.assign(Ns, std::vector<Index>(Ts, 0));
  h.ncols_x = h.ncols;
  h.cross.assign(Ns, std::vector<char>(Ts, 1));
  h.local.assign(Ns, std::vector<char>(Ts, 0));
  return c;
}

}  // namespace

LqGameSolver::LqGameSolver(const LqGameDims& d) : dims_(d) {
  check_dims(d);
  ws_ = make_workspace(d);
  cache_ = make_cache(d);
  uniform42_ =
      !d.agents.empty() && std::all_of(d.agents.begin(), d.agents.end(),
                                       [](const auto& a) { return a.x_dim == 4 && a.u_dim == 2; });
  di_shape_ = !d.agents.empty() && std::all_of(d.agents.begin(), d.agents.end(), [](const auto& a) {
    return a.x_dim == 4 && a.u_dim >= 2;
  });
  const Index N = d.num_players();
  own_agent_.assign(static_cast<size_t>(N), -1);
  for (Index i = 0; i < N; ++i)
    for (size_t a = 0; a < d.agents.size(); ++a)
      if (d.agents[a].u_off == d.u_off[static_cast<size_t>(i)] &&
          d.agents[a].u_dim == d.u_dim[static_cast<size_t>(i)] && d.agents[a].u_dim > 0)
        own_agent_[static_cast<size_t>(i)] = static_cast<Index>(a);
}

void LqGameSolver::save_rows(const LqGame& g) {
  for (size_t i = 0; i < cache_.rows.size(); ++i)
    for (size_t t = 0; t < cache_.rows[i].size(); ++t) {
      const Index n = g.nrows[i][t];
      cache_.nrows[i][t] = n;
      if (n > 0) cache_.rows[i][t].topRows(n) = g.rows[i][t].topRows(n);
    }
}

// FNV-1a style over the 64-bit words of every matrix and vector of the game but the rows (a
// change of any entry's bits changes it, up to hash collisions).
std::uint64_t LqGameSolver::fingerprint(const LqGame& g) const {
  std::uint64_t h = 1469598103934665603ull;
  auto mix = [&h](const auto& m) {
    const double* d = m.data();
    for (Index k = 0; k < m.size(); ++k) {
      std::uint64_t w = 0;
      std::memcpy(&w, d + k, sizeof w);
      h = (h ^ w) * 1099511628211ull;
      h ^= h >> 29;
    }
  };
  auto mix_all = [&mix](const auto& v) {
    for (const auto& m : v) mix(m);
  };
  mix_all(g.A);
  mix_all(g.B);
  mix_all(g.c);
  for (const auto& v : g.H) mix_all(v);
  for (const auto& v : g.q) mix_all(v);
  mix_all(g.HT);
  mix_all(g.qT);
  mix(g.x0);
  return h;
}

LqStatus LqGameSolver::run(const LqGame& g, StageEquilibrium concept_kind,
                           const LqSolverOptions& opt, LqSolution& sol, Index start,
                           LqRecovery recovery) {
  const LqStatus st = solve_from(g, concept_kind, opt, sol, start, recovery);
  save_rows(g);
  cache_.valid = true;
  cache_.game = &g;
  cache_.revision = g.revision();
  if (start >= dims_.horizon) {
    cache_.fingerprinted = check_resolve_;
    if (check_resolve_) cache_.fingerprint = fingerprint(g);
  }
  cache_.concept_kind = concept_kind;
  cached_opt_ = opt;
  return st;
}

LqStatus LqGameSolver::solve(const LqGame& g, StageEquilibrium concept_kind,
                             const LqSolverOptions& opt, LqSolution& sol, LqRecovery recovery) {
  return run(g, concept_kind, opt, sol, dims_.horizon, recovery);
}

Index LqGameSolver::first_changed_knot(const LqGame& g) const {
  for (Index t = dims_.horizon; t >= 0; --t) {
    const auto ts = static_cast<size_t>(t);
    for (size_t i = 0; i < cache_.rows.size(); ++i) {
      const Index n = g.nrows[i][ts];
      if (n != cache_.nrows[i][ts] ||
          (n > 0 && g.rows[i][ts].topRows(n) != cache_.rows[i][ts].topRows(n)))
        return t;
    }
  }
  return -1;
}

LqStatus LqGameSolver::resolve(const LqGame& g, StageEquilibrium concept_kind,
                               const LqSolverOptions& opt, LqSolution& sol, LqRecovery recovery) {
  const Index T = dims_.horizon;
  const bool same_data = cache_.valid && cache_.game == &g && cache_.revision == g.revision();
  if (same_data && check_resolve_ && cache_.fingerprinted && fingerprint(g) != cache_.fingerprint)
    throw std::logic_error(
        "LqGameSolver::resolve: the game's data (not only its rows) changed since the last "
        "solve without LqGame::data_changed()");
  Index start = T;
  if (same_data && concept_kind == cache_.concept_kind && opt == cached_opt_) {
    // Restart at the last knot whose rows changed (-1: none), from V_{changed+1} if the
    // previous solve computed it.
    start = std::max(first_changed_knot(g), cache_.low - 1);
  }
  return run(g, concept_kind, opt, sol, std::min(start, T), recovery);
}

}  // namespace mhgame::planner
