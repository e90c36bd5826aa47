#pragma once
// The solver settings of a config, shared by scene configs (`mhgame solve`, section `solver:`)
// and closed-loop scenarios (`mhgame run`, inside `planner:`): planner::SolverOptions read and
// written through its one description (planner/solver_options.hpp). Each described option with
// a config key becomes that key with its range; the library-only options keep their values.
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "common/config.hpp"
#include "planner/solver_options.hpp"

namespace mhgame::sim {

namespace detail {

/// Forwards each option of describeSolverOptions to a config visitor (config::Reader or
/// config::Writer, or one with the same calls).
template <class V>
struct SolverOptionKeys {
  V& v;

  template <class T>
  void operator()(const planner::option::Info& info, T& value, const planner::option::Range<T>& r) {
    if (!info.key) return;
    if constexpr (std::is_integral_v<T>) {
      // Config integers are ints (the ranges fit): the same messages for out-of-int values.
      int i = static_cast<int>(value);
      v(info.key, i, config::Range<int>{static_cast<int>(r.lo), static_cast<int>(r.hi)});
      value = i;
    } else {
      v(info.key, value, config::Range<T>{r.lo, r.hi});
    }
  }
  template <class T>
  void operator()(const planner::option::Info& info, T& value, const planner::option::Above<T>& r) {
    if (info.key) v(info.key, value, config::Above<T>{r.lo, r.hi});
  }
  template <class E>
  void operator()(const planner::option::Info& info, E& value,
                  const planner::option::Names<E>& names) {
    if (!info.key) return;
    config::OneOf<E> one_of;
    for (const auto& [name, e] : names) one_of.names.emplace_back(name, e);
    v(info.key, value, one_of);
  }
  void operator()(const planner::option::Info& info, bool& value, const planner::option::Flag&) {
    if (info.key) v(info.key, value);
  }
  /// One key for several members: read into the first, the others take its value.
  template <class T, class Check>
  void operator()(const planner::option::Info& info, T& value, const Check& check,
                  const planner::option::Tied<T>& tied) {
    (*this)(info, value, check);
    if (info.key) *tied.first = *tied.second = value;
  }
};

}  // namespace detail

/// The config keys of planner::SolverOptions, described into whatever section `v` reads or
/// writes (the closed loop's `planner:` section holds them beside its own keys).
template <class V>
void describeSolverFields(V& v, planner::SolverOptions& o) {
  detail::SolverOptionKeys<V> keys{v};
  planner::describeSolverOptions(keys, o);
}

}  // namespace mhgame::sim

namespace mhgame::planner {

/// As a section of its own (`solver:` in scene configs). In planner's namespace so that
/// config::Reader::section and config::Writer::section find it by argument-dependent lookup.
template <class V>
void describe(V& v, SolverOptions& o) {
  sim::describeSolverFields(v, o);
}

}  // namespace mhgame::planner
