// SolverOptions::validate() and the docs table, both from describeSolverOptions.
#include "planner/solver_options.hpp"

#include <cmath>
#include <sstream>
#include <type_traits>

namespace mhgame::planner {

namespace {

template <class T>
std::string show(const T& v) {
  std::ostringstream s;
  if constexpr (std::is_same_v<T, bool>) {
    s << (v ? "true" : "false");
  } else {
    s << v;
  }
  return s.str();
}

template <class T>
bool unbounded(const T& hi) {
  return hi == std::numeric_limits<T>::max();
}

// The allowed values as the docs and the error messages say them.
template <class T>
std::string allowed(const option::Range<T>& r) {
  if (unbounded(r.hi)) return ">= " + show(r.lo);
  return "[" + show(r.lo) + ", " + show(r.hi) + "]";
}
template <class T>
std::string allowed(const option::Above<T>& r) {
  if (unbounded(r.hi)) return "> " + show(r.lo);
  return "(" + show(r.lo) + ", " + show(r.hi) + "]";
}
template <class E>
std::string allowed(const option::Names<E>& names) {
  std::string s;
  for (const auto& [name, value] : names) s += (s.empty() ? "" : ", ") + std::string(name);
  return s;
}
std::string allowed(const option::Flag&) {
  return "true, false";
}

// The same for a message: "SolverOptions: x must be ...".
template <class T>
std::string mustBe(const option::Range<T>& r) {
  return unbounded(r.hi) ? allowed(r) : "in " + allowed(r);
}
template <class T>
std::string mustBe(const option::Above<T>& r) {
  return unbounded(r.hi) ? allowed(r) : "in " + allowed(r);
}
template <class E>
std::string mustBe(const option::Names<E>& names) {
  return "one of " + allowed(names);
}
std::string mustBe(const option::Flag& f) {
  return allowed(f);
}

template <class T>
bool within(const T& v, const option::Range<T>& r) {
  if constexpr (std::is_floating_point_v<T>) {
    if (!std::isfinite(v)) return false;
  }
  return v >= r.lo && v <= r.hi;
}
template <class T>
bool within(const T& v, const option::Above<T>& r) {
  if constexpr (std::is_floating_point_v<T>) {
    if (!std::isfinite(v)) return false;
  }
  return v > r.lo && v <= r.hi;
}
template <class E>
bool within(const E& v, const option::Names<E>& names) {
  for (const auto& [name, value] : names)
    if (value == v) return true;
  return false;
}
bool within(const bool&, const option::Flag&) {
  return true;
}

template <class T>
std::string shown(const T& v, const option::Names<T>& names) {
  for (const auto& [name, value] : names)
    if (value == v) return name;
  return "?";
}
template <class T, class Check>
std::string shown(const T& v, const Check&) {
  return show(v);
}

// Throws InvalidProblem at the first option outside its range.
struct Validator {
  template <class T, class Check>
  void operator()(const option::Info& info, const T& v, const Check& check) const {
    if (!within(v, check))
      throw InvalidProblem(std::string("SolverOptions: ") + info.member + " must be " +
                           mustBe(check) + ", got " + shown(v, check));
  }
  template <class T, class Check>
  void operator()(const option::Info& info, const T& v, const Check& check,
                  const option::Tied<const T>& tied) const {
    (*this)(info, v, check);
    (*this)(info, *tied.first, check);
    (*this)(info, *tied.second, check);
  }
};

// One table row per option.
struct TableWriter {
  std::string& out;
  template <class T, class Check>
  void operator()(const option::Info& info, const T& v, const Check& check) const {
    out += std::string("| ") + (info.key ? "`" + std::string(info.key) + "`" : "(library only)") +
           " | `" + info.member + "` | " + shown(v, check) + " | " + allowed(check) + " | " +
           info.doc + " |\n";
  }
  template <class T, class Check>
  void operator()(const option::Info& info, const T& v, const Check& check,
                  const option::Tied<const T>&) const {
    (*this)(info, v, check);
  }
};

}  // namespace

void SolverOptions::validate() const {
  Validator v;
  describeSolverOptions(v, *this);
}

std::string solverOptionsTable() {
  std::string out =
      "| key | member | default | allowed | meaning |\n"
      "|-----|--------|---------|---------|---------|\n";
  TableWriter w{out};
  const SolverOptions defaults{};
  describeSolverOptions(w, defaults);
  return out;
}

}  // namespace mhgame::planner
