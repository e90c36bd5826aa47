#pragma once
// Typed YAML configs with defaults, validation and command-line overrides.
//
// One description per config struct serves both reading and writing:
//
//   template <class V> void describe(V& v, SolverConfig& c) {
//     v("max_iterations", c.max_iterations, config::Range<int>{1, 10000});
//     v("stage_equilibrium", c.concept, config::OneOf<Concept>{{"nash", kNash}, ...});
//     v.section("line_search", c.line_search);
//   }
//
// `config::Reader` walks a YAML node with it (type and range checks, unknown keys with the
// closest valid key, required keys), `config::Writer` turns the struct back into YAML (the
// effective config written beside every output). Every error names the file, line and column,
// the key path, what was expected and what was found; a value that came from `--set` names the
// override instead of a file position.
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace mhgame::config {

/// A configuration error. what() is the full message; the parts are kept for tests and tools.
class ConfigError : public std::runtime_error {
 public:
  ConfigError(std::string location, std::string key_path, std::string message);
  const std::string& location() const { return location_; }  ///< "file:line:col" or "--set k=v"
  const std::string& keyPath() const { return key_path_; }
  const std::string& detail() const { return detail_; }

 private:
  std::string location_, key_path_, detail_;
};

/// A loaded YAML document plus the overrides applied to it.
class Document {
 public:
  /// Parses `path`. Throws ConfigError (naming the file, line and column) on a missing file or
  /// a YAML syntax error.
  static Document fromFile(const std::string& path);
  /// Parses YAML text; `origin` is used as the file name in messages.
  static Document fromString(const std::string& text, const std::string& origin);

  /// Applies `key.path=value` (the value is parsed as a YAML scalar, list or map). Creates
  /// intermediate maps as needed; a key that is not valid is reported when the document is read.
  /// Throws ConfigError for a malformed assignment.
  void applyOverride(const std::string& assignment);

  const YAML::Node& root() const { return root_; }
  const std::string& file() const { return file_; }
  /// The node at a key path such as "a.b[2].c" (undefined if absent).
  YAML::Node nodeAt(const std::string& key_path) const;
  /// Where the value at `key_path` came from: "file:line:col", or "--set key=value".
  std::string locate(const YAML::Node& node, const std::string& key_path) const;

 private:
  YAML::Node root_;
  std::string file_;
  std::map<std::string, std::string> overrides_;  // key path -> original assignment
};

/// Whether a key must be present.
enum class Need { kOptional, kRequired };

/// No check beyond the type.
struct NoCheck {
  template <class T>
  std::optional<std::string> operator()(const T&) const {
    return std::nullopt;
  }
  std::string describe() const { return ""; }
};

/// A closed numeric range [lo, hi].
template <class T>
struct Range {
  T lo, hi;
  std::optional<std::string> operator()(const T& v) const {
    if constexpr (std::is_floating_point_v<T>) {
      if (!std::isfinite(v)) return "a finite number";
    }
    if (v < lo || v > hi) return describe();
    return std::nullopt;
  }
  std::string describe() const {
    std::ostringstream s;
    s << "a value in [" << lo << ", " << hi << "]";
    return s.str();
  }
};

/// An open-below numeric range (lo, hi].
template <class T>
struct Above {
  T lo;
  T hi = std::numeric_limits<T>::max();
  std::optional<std::string> operator()(const T& v) const {
    if constexpr (std::is_floating_point_v<T>) {
      if (!std::isfinite(v)) return "a finite number";
    }
    if (!(v > lo) || v > hi) return describe();
    return std::nullopt;
  }
  std::string describe() const {
    std::ostringstream s;
    s << "a value > " << lo;
    if (hi != std::numeric_limits<T>::max()) s << " and <= " << hi;
    return s.str();
  }
};

/// A value read as one of a fixed set of names.
template <class E>
struct OneOf {
  std::vector<std::pair<std::string, E>> names;
  std::string describe() const {
    std::string s = "one of ";
    for (size_t i = 0; i < names.size(); ++i) s += (i ? ", " : "") + names[i].first;
    return s;
  }
};

/// Levenshtein distance, for "did you mean".
size_t editDistance(const std::string& a, const std::string& b);
/// The candidate closest to `key` (empty if none is reasonably close).
std::string closestKey(const std::string& key, const std::vector<std::string>& candidates);

template <class T>
std::string typeName() {
  if constexpr (std::is_same_v<T, bool>) {
    return "a boolean (true or false)";
  } else if constexpr (std::is_integral_v<T>) {
    return "an integer";
  } else if constexpr (std::is_floating_point_v<T>) {
    return "a number";
  } else if constexpr (std::is_same_v<T, std::string>) {
    return "a string";
  } else {
    return "a value";
  }
}

/// Reads a struct from a YAML map through its describe() function.
class Reader {
 public:
  Reader(const Document& doc, YAML::Node node, std::string path);

  /// A scalar (bool, integer, double, string) with an optional check.
  template <class T, class Check = NoCheck>
  void operator()(const char* key, T& value, const Check& check = {}, Need need = Need::kOptional) {
    YAML::Node n = child(key, need);
    if (!n) return;
    T parsed{};
    if (!n.IsScalar() || !convertScalar(n, parsed)) fail(n, keyPath(key), expectation<T>(check), n);
    if (auto err = check(parsed)) fail(n, keyPath(key), *err, n);
    value = parsed;
  }

  /// A name from a fixed set.
  template <class E>
  void operator()(const char* key, E& value, const OneOf<E>& names, Need need = Need::kOptional) {
    YAML::Node n = child(key, need);
    if (!n) return;
    std::string s;
    if (n.IsScalar()) {
      s = n.Scalar();
      for (const auto& [name, v] : names.names) {
        if (name == s) {
          value = v;
          return;
        }
      }
    }
    std::vector<std::string> all;
    for (const auto& kv : names.names) all.push_back(kv.first);
    std::string hint = closestKey(s, all);
    fail(n, keyPath(key),
         names.describe() + (hint.empty() ? "" : " (did you mean '" + hint + "'?)"), n);
  }

  /// An optional scalar: absent (or null) stays empty.
  template <class T, class Check = NoCheck>
  void operator()(const char* key, std::optional<T>& value, const Check& check = {},
                  Need need = Need::kOptional) {
    const YAML::Node& map = node_;
    YAML::Node n = map[key];
    if (n.IsDefined() && n.IsNull()) {
      claimed_.insert(key);
      known_.emplace_back(key);
      value.reset();
      return;
    }
    T v = value.value_or(T{});
    const bool present = n.IsDefined();
    (*this)(key, v, check, need);
    if (present) value = v;
  }

  /// A list of numbers, optionally of a fixed length.
  void operator()(const char* key, std::vector<double>& value, int length = -1,
                  Need need = Need::kOptional);
  /// A list of strings.
  void operator()(const char* key, std::vector<std::string>& value, Need need = Need::kOptional);
  /// A map from names to numbers, each number checked.
  template <class Check = NoCheck>
  void operator()(const char* key, std::map<std::string, double>& value, const Check& check = {},
                  Need need = Need::kOptional) {
    YAML::Node n = child(key, need);
    if (!n) return;
    if (!n.IsMap()) fail(n, keyPath(key), "a map from names to numbers", n);
    std::map<std::string, double> out;
    for (const auto& kv : n) {
      const std::string name = kv.first.as<std::string>();
      double d = 0;
      if (!kv.second.IsScalar() || !convertScalar(kv.second, d))
        fail(kv.second, keyPath(key) + "." + name, expectation<double>(check), kv.second);
      if (auto err = check(d)) fail(kv.second, keyPath(key) + "." + name, *err, kv.second);
      out[name] = d;
    }
    value = std::move(out);
  }

  /// A nested struct with its own describe().
  template <class S>
  void section(const char* key, S& s, Need need = Need::kOptional) {
    YAML::Node n = child(key, need);
    if (!n) return;
    if (!n.IsMap()) fail(n, keyPath(key), "a map (a section of keys)", n);
    Reader sub(*doc_, n, keyPath(key));
    describe(sub, s);
    sub.finish();
  }

  /// A list of structs, each with its own describe(). `make` gives a default element.
  template <class S>
  void list(const char* key, std::vector<S>& out, Need need = Need::kOptional,
            size_t min_size = 0) {
    YAML::Node n = child(key, need);
    if (!n) return;
    if (!n.IsSequence()) fail(n, keyPath(key), "a list", n);
    if (n.size() < min_size)
      fail(n, keyPath(key), "a list of at least " + std::to_string(min_size) + " entries", n);
    std::vector<S> items;
    for (size_t i = 0; i < n.size(); ++i) {
      const std::string p = keyPath(key) + "[" + std::to_string(i) + "]";
      if (!n[i].IsMap()) fail(n[i], p, "a map (a section of keys)", n[i]);
      S item{};
      Reader sub(*doc_, n[i], p);
      describe(sub, item);
      sub.finish();
      items.push_back(std::move(item));
    }
    out = std::move(items);
  }

  /// A list of structs where each element starts from `init(sub_reader, element)` (for example
  /// to inherit from another entry) before its describe() runs.
  template <class S, class Init>
  void listWith(const char* key, std::vector<S>& out, Init init, Need need = Need::kOptional) {
    YAML::Node n = child(key, need);
    if (!n) return;
    if (!n.IsSequence()) fail(n, keyPath(key), "a list", n);
    std::vector<S> items;
    for (size_t i = 0; i < n.size(); ++i) {
      const std::string p = keyPath(key) + "[" + std::to_string(i) + "]";
      if (!n[i].IsMap()) fail(n[i], p, "a map (a section of keys)", n[i]);
      S item{};
      Reader sub(*doc_, n[i], p);
      init(sub, item);
      describe(sub, item);
      sub.finish();
      items.push_back(std::move(item));
    }
    out = std::move(items);
  }

  /// Throws a ConfigError for the value at a full key path such as "hypotheses[1].p"
  /// (for checks across fields, after the fields are read).
  [[noreturn]] void failAt(const std::string& key_path, const std::string& message) const;

  /// Reports every key of this map that no field claimed, with the closest valid key.
  void finish() const;

  /// Throws a ConfigError located at `node` (use for cross-field validation).
  [[noreturn]] void fail(const YAML::Node& node, const std::string& key_path,
                         const std::string& expected, const YAML::Node& found) const;
  [[noreturn]] void failHere(const std::string& key, const std::string& message) const;

  const std::string& path() const { return path_; }
  std::string keyPath(const std::string& key) const {
    return path_.empty() ? key : path_ + "." + key;
  }

 private:
  YAML::Node child(const char* key, Need need);
  template <class T>
  static bool convertScalar(const YAML::Node& n, T& out) {
    try {
      out = n.as<T>();
      if constexpr (std::is_same_v<T, std::string>) return true;
      return true;
    } catch (const YAML::Exception&) {
      return false;
    }
  }
  template <class T, class Check>
  static std::string expectation(const Check& check) {
    std::string d = check.describe();
    return typeName<T>() + (d.empty() ? "" : ", " + d);
  }

  const Document* doc_;
  YAML::Node node_;
  std::string path_;
  std::set<std::string> claimed_;
  std::vector<std::string> known_;
};

/// Writes a struct back to YAML through its describe() function.
class Writer {
 public:
  explicit Writer(YAML::Node node) : node_(std::move(node)) {}

  template <class T, class Check = NoCheck>
  void operator()(const char* key, T& value, const Check& = {}, Need = Need::kOptional) {
    node_[key] = value;
  }
  template <class E>
  void operator()(const char* key, E& value, const OneOf<E>& names, Need = Need::kOptional) {
    for (const auto& [name, v] : names.names)
      if (v == value) node_[key] = name;
  }
  template <class T, class Check = NoCheck>
  void operator()(const char* key, std::optional<T>& value, const Check& = {},
                  Need = Need::kOptional) {
    if (value) {
      node_[key] = *value;
    } else {
      node_[key] = YAML::Node(YAML::NodeType::Null);
    }
  }
  void operator()(const char* key, std::vector<std::string>& value, Need = Need::kOptional) {
    YAML::Node seq(YAML::NodeType::Sequence);
    for (const auto& v : value) seq.push_back(v);
    seq.SetStyle(YAML::EmitterStyle::Flow);
    node_[key] = seq;
  }
  void operator()(const char* key, std::vector<double>& value, int = -1, Need = Need::kOptional) {
    YAML::Node seq(YAML::NodeType::Sequence);
    for (double d : value) seq.push_back(d);
    seq.SetStyle(YAML::EmitterStyle::Flow);
    node_[key] = seq;
  }
  template <class Check = NoCheck>
  void operator()(const char* key, std::map<std::string, double>& value, const Check& = {},
                  Need = Need::kOptional) {
    YAML::Node m(YAML::NodeType::Map);
    for (const auto& [k, v] : value) m[k] = v;
    node_[key] = m;
  }
  template <class S>
  void section(const char* key, S& s, Need = Need::kOptional) {
    YAML::Node m(YAML::NodeType::Map);
    Writer sub(m);
    describe(sub, s);
    node_[key] = m;
  }
  template <class S>
  void list(const char* key, std::vector<S>& items, Need = Need::kOptional, size_t = 0) {
    YAML::Node seq(YAML::NodeType::Sequence);
    for (auto& item : items) {
      YAML::Node m(YAML::NodeType::Map);
      Writer sub(m);
      describe(sub, item);
      seq.push_back(m);
    }
    node_[key] = seq;
  }
  template <class S, class Init>
  void listWith(const char* key, std::vector<S>& items, Init, Need need = Need::kOptional) {
    list(key, items, need);
  }
  [[noreturn]] void failAt(const std::string&, const std::string&) const {
    throw std::logic_error("Writer::failAt");
  }
  void finish() const {}
  [[noreturn]] void failHere(const std::string&, const std::string&) const {
    throw std::logic_error("Writer::failHere");
  }

 private:
  YAML::Node node_;
};

/// YAML text as JSON (maps, lists, and scalars as numbers, booleans, null or strings).
std::string yamlToJsonText(const std::string& yaml_text);

/// Reads a whole document into `out` (the root must be a map).
template <class S>
void read(const Document& doc, S& out) {
  if (!doc.root().IsMap()) {
    throw ConfigError(doc.file() + ":1:1", "(root)", "expected a map of keys at the top level");
  }
  Reader r(doc, doc.root(), "");
  describe(r, out);
  r.finish();
}

/// Loads `path`, applies the overrides, and reads it into a value of type S.
template <class S>
S load(const std::string& path, const std::vector<std::string>& overrides = {}) {
  Document doc = Document::fromFile(path);
  for (const auto& o : overrides) doc.applyOverride(o);
  S out{};
  read(doc, out);
  return out;
}

/// The struct as YAML text (the effective config).
template <class S>
std::string toYaml(const S& value) {
  YAML::Node root(YAML::NodeType::Map);
  Writer w(root);
  S copy = value;
  describe(w, copy);
  YAML::Emitter e;
  e.SetDoublePrecision(17);
  e << root;
  return std::string(e.c_str()) + "\n";
}

}  // namespace mhgame::config
