// Implementation of the typed YAML config reader: documents, overrides, locations, messages.
#include "common/config.hpp"

#include <algorithm>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

namespace mhgame::config {
namespace {

std::string describeFound(const YAML::Node& n) {
  if (!n || n.IsNull()) return "nothing (null)";
  if (n.IsScalar()) return "'" + n.Scalar() + "'";
  if (n.IsSequence()) return "a list";
  if (n.IsMap()) return "a map";
  return "an unknown node";
}

std::string markString(const std::string& file, const YAML::Mark& m) {
  if (m.is_null()) return file;
  return file + ":" + std::to_string(m.line + 1) + ":" + std::to_string(m.column + 1);
}

std::vector<std::string> splitPath(const std::string& path) {
  std::vector<std::string> parts;
  std::string cur;
  for (char c : path) {
    if (c == '.') {
      parts.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  parts.push_back(cur);
  return parts;
}

// Deeper than this is not a config: a bound on the walk below (and a clear message instead of
// a stack overflow on a file of nested brackets).
constexpr int kMaxNesting = 64;

// yaml-cpp keeps both entries of a key written twice in one mapping, and a lookup returns the
// first: the second would be dropped without a word. Every mapping is checked for that.
void checkKeys(const YAML::Node& n, const std::string& file, const std::string& path, int depth) {
  if (depth > kMaxNesting) {
    throw ConfigError(
        markString(file, n.Mark()), "",
        "nesting deeper than " + std::to_string(kMaxNesting) + " levels: not a config file");
  }
  if (n.IsSequence()) {
    for (std::size_t i = 0; i < n.size(); ++i)
      checkKeys(n[i], file, path + "[" + std::to_string(i) + "]", depth + 1);
    return;
  }
  if (!n.IsMap()) return;
  std::vector<std::pair<std::string, YAML::Mark>> seen;
  for (auto it = n.begin(); it != n.end(); ++it) {
    if (it->first.IsScalar()) {
      const std::string key = it->first.Scalar();
      const YAML::Mark mark = it->first.Mark();
      for (const auto& [other, first] : seen) {
        if (other == key) {
          throw ConfigError(markString(file, mark), path.empty() ? key : path + "." + key,
                            "duplicate key: '" + key + "' is also set at line " +
                                std::to_string(first.line + 1) +
                                " of the same mapping (write each key once)");
        }
      }
      seen.emplace_back(key, mark);
    }
    const std::string sub = it->first.IsScalar() ? it->first.Scalar() : "?";
    checkKeys(it->second, file, path.empty() ? sub : path + "." + sub, depth + 1);
  }
}

// A config larger than this is not one (a device or a data file given by mistake).
constexpr std::uintmax_t kMaxConfigBytes = 16u << 20;

}  // namespace

ConfigError::ConfigError(std::string location, std::string key_path, std::string message)
    : std::runtime_error(location + ": " + (key_path.empty() ? "" : key_path + ": ") + message),
      location_(std::move(location)),
      key_path_(std::move(key_path)),
      detail_(std::move(message)) {}

Document Document::fromFile(const std::string& path) {
  std::error_code ec;
  const auto st = std::filesystem::status(path, ec);
  if (std::filesystem::is_directory(st))
    throw ConfigError(path, "", "is a directory, not a config file");
  if (std::filesystem::exists(st) && !std::filesystem::is_regular_file(st))
    throw ConfigError(path, "", "is not a regular file (a device or a pipe?), not a config file");
  if (std::filesystem::exists(st)) {
    const auto bytes = std::filesystem::file_size(path, ec);
    if (!ec && bytes > kMaxConfigBytes) {
      throw ConfigError(path, "",
                        "is " + std::to_string(bytes) + " bytes; a config file is at most " +
                            std::to_string(kMaxConfigBytes) + " bytes");
    }
  }
  std::ifstream in(path);
  if (!in) throw ConfigError(path, "", "cannot open the config file (does it exist?)");
  std::stringstream ss;
  ss << in.rdbuf();
  return fromString(ss.str(), path);
}

Document Document::fromString(const std::string& text, const std::string& origin) {
  Document d;
  d.file_ = origin;
  try {
    d.root_ = YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    throw ConfigError(markString(origin, e.mark), "", "YAML syntax error: " + e.msg);
  } catch (const YAML::Exception& e) {
    throw ConfigError(markString(origin, e.mark), "", "cannot read the YAML: " + e.msg);
  }
  if (!d.root_ || d.root_.IsNull()) d.root_ = YAML::Node(YAML::NodeType::Map);
  checkKeys(d.root_, origin, "", 0);
  return d;
}

void Document::applyOverride(const std::string& assignment) {
  const auto eq = assignment.find('=');
  const std::string where = "--set " + assignment;
  if (eq == std::string::npos || eq == 0) {
    throw ConfigError(where, "",
                      "expected --set key.path=value (for example solver.max_iterations=50)");
  }
  const std::string path = assignment.substr(0, eq);
  const std::string text = assignment.substr(eq + 1);
  const auto parts = splitPath(path);
  for (const auto& p : parts) {
    if (p.empty()) throw ConfigError(where, path, "empty key in the key path");
  }
  YAML::Node value;
  try {
    value = YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    throw ConfigError(where, path, "the value is not valid YAML: " + e.msg);
  }
  if (!root_.IsMap()) throw ConfigError(where, path, "the document's top level is not a map");
  // Walk with fresh handles (yaml-cpp nodes are references; reassigning one would alias).
  std::vector<YAML::Node> chain{root_};
  for (size_t i = 0; i + 1 < parts.size(); ++i) {
    YAML::Node next = chain.back()[parts[i]];
    if (!next.IsDefined() || next.IsNull()) {
      chain.back()[parts[i]] = YAML::Node(YAML::NodeType::Map);
      next.reset(chain.back()[parts[i]]);
    } else if (!next.IsMap()) {
      std::string prefix;
      for (size_t j = 0; j <= i; ++j) prefix += (j ? "." : "") + parts[j];
      throw ConfigError(where, prefix, "is not a section, so it has no key '" + parts[i + 1] + "'");
    }
    chain.push_back(next);
  }
  chain.back()[parts.back()] = value;
  overrides_[path] = assignment;
}

std::string Document::locate(const YAML::Node& node, const std::string& key_path) const {
  // A value set on the command line, or inside a section created by one.
  for (const auto& [path, assignment] : overrides_) {
    if (key_path == path || key_path.rfind(path + ".", 0) == 0 ||
        key_path.rfind(path + "[", 0) == 0)
      return "--set " + assignment;
  }
  if (node && !node.Mark().is_null()) return markString(file_, node.Mark());
  // A section that is in no file: created by a --set of a key below it (--set foo.bar=1).
  for (const auto& [path, assignment] : overrides_) {
    if (path.rfind(key_path + ".", 0) == 0) return "--set " + assignment;
  }
  return file_;
}

YAML::Node Document::nodeAt(const std::string& key_path) const {
  // Walk with reset() (rebinding the handle) and const access: plain assignment between
  // yaml-cpp nodes would overwrite the tree, and non-const operator[] could insert keys.
  YAML::Node cur;
  cur.reset(root_);
  size_t i = 0;
  while (i < key_path.size() && cur.IsDefined()) {
    if (key_path[i] == '.') {
      ++i;
      continue;
    }
    if (key_path[i] == '[') {
      const size_t close = key_path.find(']', i);
      if (close == std::string::npos) return YAML::Node(YAML::NodeType::Undefined);
      const size_t index = std::stoul(key_path.substr(i + 1, close - i - 1));
      if (!cur.IsSequence() || index >= cur.size()) return YAML::Node(YAML::NodeType::Undefined);
      const YAML::Node& seq = cur;
      const YAML::Node item = seq[index];
      cur.reset(item);
      i = close + 1;
      continue;
    }
    size_t end = key_path.find_first_of(".[", i);
    if (end == std::string::npos) end = key_path.size();
    if (!cur.IsMap()) return YAML::Node(YAML::NodeType::Undefined);
    const YAML::Node& map = cur;
    const YAML::Node child = map[key_path.substr(i, end - i)];
    if (!child.IsDefined()) return YAML::Node(YAML::NodeType::Undefined);  // no zombie reset
    cur.reset(child);
    i = end;
  }
  return cur;
}

size_t editDistance(const std::string& a, const std::string& b) {
  std::vector<size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t sub = prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1);
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, sub});
    }
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

std::string closestKey(const std::string& key, const std::vector<std::string>& candidates) {
  std::string best;
  size_t best_d = std::numeric_limits<size_t>::max();
  for (const auto& c : candidates) {
    const size_t d = editDistance(key, c);
    if (d < best_d) {
      best_d = d;
      best = c;
    }
  }
  // Only suggest when the key is plausibly a typo of the candidate.
  const size_t limit = std::max<size_t>(2, std::max(key.size(), best.size()) / 2);
  return best_d <= limit ? best : std::string();
}

Reader::Reader(const Document& doc, YAML::Node node, std::string path)
    : doc_(&doc), node_(std::move(node)), path_(std::move(path)) {}

YAML::Node Reader::child(const char* key, Need need) {
  claimed_.insert(key);
  known_.emplace_back(key);
  const YAML::Node& map = node_;  // const access never inserts keys
  YAML::Node n = map[key];
  if (!n.IsDefined()) {
    if (need == Need::kRequired)
      throw ConfigError(doc_->locate(node_, path_), keyPath(key), "missing required key");
    return YAML::Node(YAML::NodeType::Undefined);
  }
  return n;
}

void Reader::operator()(const char* key, std::vector<double>& value, int length, Need need) {
  YAML::Node n = child(key, need);
  if (!n) return;
  const std::string what =
      length >= 0 ? "a list of " + std::to_string(length) + " numbers" : "a list of numbers";
  if (!n.IsSequence() || (length >= 0 && static_cast<int>(n.size()) != length))
    fail(n, keyPath(key), what, n);
  std::vector<double> out;
  for (size_t i = 0; i < n.size(); ++i) {
    double d = 0;
    if (!n[i].IsScalar() || !convertScalar(n[i], d) || !std::isfinite(d))
      fail(n[i], keyPath(key) + "[" + std::to_string(i) + "]", "a finite number", n[i]);
    out.push_back(d);
  }
  value = std::move(out);
}

void Reader::operator()(const char* key, std::vector<std::string>& value, Need need) {
  YAML::Node n = child(key, need);
  if (!n) return;
  if (!n.IsSequence()) fail(n, keyPath(key), "a list of names", n);
  std::vector<std::string> out;
  for (size_t i = 0; i < n.size(); ++i) {
    if (!n[i].IsScalar()) fail(n[i], keyPath(key) + "[" + std::to_string(i) + "]", "a name", n[i]);
    out.push_back(n[i].Scalar());
  }
  value = std::move(out);
}

void Reader::finish() const {
  for (const auto& kv : node_) {
    const std::string k = kv.first.as<std::string>();
    if (claimed_.count(k)) continue;
    std::string msg = "unknown key";
    const std::string hint = closestKey(k, known_);
    if (!hint.empty()) msg += "; did you mean '" + hint + "'?";
    std::vector<std::string> sorted = known_;
    std::sort(sorted.begin(), sorted.end());
    msg += " (valid keys here: ";
    for (size_t i = 0; i < sorted.size(); ++i) msg += (i ? ", " : "") + sorted[i];
    msg += ")";
    throw ConfigError(doc_->locate(kv.first, keyPath(k)), keyPath(k), msg);
  }
}

void Reader::fail(const YAML::Node& node, const std::string& key_path, const std::string& expected,
                  const YAML::Node& found) const {
  throw ConfigError(doc_->locate(node, key_path), key_path,
                    "expected " + expected + ", got " + describeFound(found));
}

void Reader::failAt(const std::string& key_path, const std::string& message) const {
  throw ConfigError(doc_->locate(doc_->nodeAt(key_path), key_path), key_path, message);
}

void Reader::failHere(const std::string& key, const std::string& message) const {
  const YAML::Node& map = node_;
  YAML::Node n = map[key];
  throw ConfigError(doc_->locate(n.IsDefined() ? n : node_, keyPath(key)), keyPath(key), message);
}

namespace {
nlohmann::json toJson(const YAML::Node& n) {
  if (!n || n.IsNull()) return nullptr;
  if (n.IsSequence()) {
    nlohmann::json a = nlohmann::json::array();
    for (const auto& e : n) a.push_back(toJson(e));
    return a;
  }
  if (n.IsMap()) {
    nlohmann::json o = nlohmann::json::object();
    for (const auto& kv : n) o[kv.first.as<std::string>()] = toJson(kv.second);
    return o;
  }
  const std::string& s = n.Scalar();
  if (n.Tag() == "!") return s;  // quoted: a string
  if (s == "true" || s == "false") return s == "true";
  if (s == "~" || s == "null") return nullptr;
  try {
    size_t used = 0;
    const long long i = std::stoll(s, &used);
    if (used == s.size()) return i;
  } catch (const std::exception&) {
  }
  try {
    size_t used = 0;
    const double d = std::stod(s, &used);
    if (used == s.size() && std::isfinite(d)) return d;
  } catch (const std::exception&) {
  }
  return s;
}
}  // namespace

std::string yamlToJsonText(const std::string& yaml_text) {
  return toJson(YAML::Load(yaml_text)).dump();
}

}  // namespace mhgame::config
