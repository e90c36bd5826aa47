// The sweep file: reading, validation before any run, expansion into runs, worker command line.
#include "experiments/sweep_config.hpp"

#include <limits.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>

namespace mhgame::sim {
namespace fs = std::filesystem;

const std::vector<std::string>& plannerVariants() {
  static const std::vector<std::string> names{"game", "ignore", "cautious", "predict_then_plan",
                                              "sumo"};
  return names;
}

namespace {

// The node at a key path "a.b[2].c", or an undefined node. (Document::nodeAt throws
// YAML::InvalidNode for a missing key with yaml-cpp 0.7, so this walks by iteration.)
YAML::Node findNode(const YAML::Node& root, const std::string& key_path) {
  YAML::Node cur;
  cur.reset(root);
  size_t i = 0;
  while (i < key_path.size()) {
    if (key_path[i] == '.') {
      ++i;
      continue;
    }
    if (key_path[i] == '[') {
      const size_t close = key_path.find(']', i);
      if (close == std::string::npos || !cur.IsSequence())
        return YAML::Node(YAML::NodeType::Undefined);
      const size_t index = std::stoul(key_path.substr(i + 1, close - i - 1));
      if (index >= cur.size()) return YAML::Node(YAML::NodeType::Undefined);
      size_t k = 0;
      bool found = false;
      for (auto it = cur.begin(); it != cur.end(); ++it, ++k) {
        if (k == index) {
          YAML::Node next = *it;
          cur.reset(next);
          found = true;
          break;
        }
      }
      if (!found) return YAML::Node(YAML::NodeType::Undefined);
      i = close + 1;
      continue;
    }
    size_t end = key_path.find_first_of(".[", i);
    if (end == std::string::npos) end = key_path.size();
    if (!cur.IsMap()) return YAML::Node(YAML::NodeType::Undefined);
    const std::string key = key_path.substr(i, end - i);
    bool found = false;
    for (const auto& kv : cur) {
      if (kv.first.IsScalar() && kv.first.Scalar() == key) {
        YAML::Node next = kv.second;
        cur.reset(next);
        found = true;
        break;
      }
    }
    if (!found) return YAML::Node(YAML::NodeType::Undefined);
    i = end;
  }
  return cur;
}

// Everything the sweep file holds, read in one describe().
struct SweepFile {
  SweepSpec* s;
};

template <class V>
void describe(V& v, SweepFile& f) {
  SweepSpec& s = *f.s;
  v("name", s.name);
  v("base", s.base);
  ScenarioMap scenarios{&s.scenarios};
  v.section("scenarios", scenarios);
  GridMap grid{&s.grid};
  v.section("grid", grid);
  // Each point's keys were read from the document beforehand; copy them into the fresh element.
  const std::vector<GridPoint> prepared = s.points;
  size_t next = 0;
  v.listWith("points", s.points, [&](auto&, GridPoint& p) {
    if (next < prepared.size()) p = prepared[next];
    ++next;
  });
  v.section("seeds", s.seeds, config::Need::kRequired);
  v("variants", s.variants);
  v("set", s.set);
  v("timeout_s", s.timeout_s, config::Above<double>{0.0});
  v("jobs", s.jobs, config::Range<int>{1, 1024});
  v("command", s.command);
  v("run_args", s.run_args);
  v.section("slurm", s.slurm);
}

std::string readText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Every leaf key path of a YAML map ("a.b.c"), for "did you mean".
void leafPaths(const YAML::Node& n, const std::string& prefix, std::vector<std::string>& out) {
  if (n.IsMap()) {
    for (const auto& kv : n) {
      const std::string k = kv.first.as<std::string>();
      leafPaths(kv.second, prefix.empty() ? k : prefix + "." + k, out);
    }
  } else if (!prefix.empty()) {
    out.push_back(prefix);
  }
}

std::string locateKey(const config::Document& doc, const std::string& section,
                      const std::string& key) {
  const YAML::Node sec = findNode(doc.root(), section);
  if (sec.IsDefined() && sec.IsMap()) {
    for (const auto& kv : sec)
      if (kv.first.as<std::string>() == key) return doc.locate(kv.first, section + "." + key);
  }
  return doc.locate(sec, section);
}

std::string safeName(const std::string& s) {
  std::string out;
  for (char c : s) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '.' || c == '-' || c == '_' || c == '=';
    out += ok ? c : '_';
  }
  return out;
}

// The names of `scenarios:` are data: collected before describe() claims them.
void collectScenarioNames(const config::Document& doc, SweepSpec& s) {
  const YAML::Node scenarios = findNode(doc.root(), "scenarios");
  if (scenarios.IsDefined() && scenarios.IsMap()) {
    for (const auto& kv : scenarios) s.scenarios.push_back({kv.first.as<std::string>(), "", ""});
  }
}

// `base:` or `scenarios:` (exactly one), resolved against the sweep file's folder; every file
// must exist. Sets s.base_path (the first scenario's with `scenarios:`).
void resolveScenarios(const config::Document& doc, const fs::path& file, SweepSpec& s) {
  auto failAt = [&](const std::string& key_path, const std::string& msg) {
    throw config::ConfigError(doc.locate(findNode(doc.root(), key_path), key_path), key_path, msg);
  };
  auto resolve = [&](const std::string& written) {
    const fs::path p(written);
    return (p.is_absolute() ? p : (file.parent_path() / p)).lexically_normal().string();
  };
  const bool has_map = findNode(doc.root(), "scenarios").IsDefined();
  if (!s.base.empty() && has_map)
    failAt("scenarios",
           "give either `base:` (one scenario) or `scenarios:` (name: file, several), not both");
  if (s.base.empty() && !has_map)
    failAt("base",
           "missing required key: give `base:` (the scenario file) or `scenarios:` "
           "(name: file, one or more)");
  if (!s.base.empty()) {
    s.base_path = resolve(s.base);
    if (!fs::is_regular_file(s.base_path))
      failAt("base", "the base scenario '" + s.base_path + "' does not exist");
    return;
  }
  if (s.scenarios.empty())
    failAt("scenarios", "the map of scenarios is empty: give name: file entries");
  for (auto& e : s.scenarios) {
    const std::string key = "scenarios." + e.name;
    const bool safe = !e.name.empty() && std::all_of(e.name.begin(), e.name.end(), [](char c) {
      return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.';
    });
    if (!safe)
      failAt(key, "the scenario name '" + e.name +
                      "' must be letters, digits, '_', '-' or '.' (it names run folders)");
    e.path = resolve(e.file);
    if (!fs::is_regular_file(e.path))
      failAt(key, "the scenario '" + e.name + "' file '" + e.path + "' does not exist");
  }
  s.base_path = s.scenarios.front().path;
}

// The scenario files the runs start from: `base`, or each of `scenarios`.
std::vector<std::string> basePaths(const SweepSpec& s) {
  if (s.scenarios.empty()) return {s.base_path};
  std::vector<std::string> out;
  for (const auto& e : s.scenarios) out.push_back(e.path);
  return out;
}

SweepSpec parseDocument(const config::Document& doc, const std::string& origin,
                        const KeyCheck& check) {
  SweepSpec s;
  collectScenarioNames(doc, s);
  // The grid's and points' keys are data: collect them first so describe() can claim them.
  const YAML::Node grid = findNode(doc.root(), "grid");
  if (grid.IsDefined() && grid.IsMap()) {
    for (const auto& kv : grid) s.grid.push_back({kv.first.as<std::string>(), {}});
  }
  const YAML::Node points = findNode(doc.root(), "points");
  if (points.IsDefined() && points.IsSequence()) {
    for (size_t i = 0; i < points.size(); ++i) {
      GridPoint p;
      if (points[i].IsMap())
        for (const auto& kv : points[i]) p.values.push_back({kv.first.as<std::string>(), ""});
      s.points.push_back(std::move(p));
    }
  }
  SweepFile f{&s};
  config::read(doc, f);

  auto failAt = [&](const std::string& key_path, const std::string& msg) {
    throw config::ConfigError(doc.locate(findNode(doc.root(), key_path), key_path), key_path, msg);
  };
  fs::path file = fs::absolute(origin).lexically_normal();
  s.file = file.string();
  if (s.name.empty()) s.name = file.stem().string();
  for (char c : s.name) {
    if (c == '/' || c == '\\' || c == '\0' || c == '\n')
      failAt("name", "the sweep name must not contain '/', '\\' or control characters");
  }
  resolveScenarios(doc, file, s);

  // The parameter space must not be empty.
  if (s.grid.empty() && s.points.empty()) {
    failAt(grid.IsDefined() ? "grid" : "base",
           "the sweep has an empty grid: give `grid:` (key: [values]) or `points:`");
  }
  for (const auto& axis : s.grid) s.key_locations[axis.key] = locateKey(doc, "grid", axis.key);
  for (size_t i = 0; i < s.points.size(); ++i) {
    for (const auto& kv : s.points[i].values) {
      const std::string p = "points[" + std::to_string(i) + "]";
      s.key_locations.emplace(kv.first, doc.locate(findNode(doc.root(), p), p));
    }
  }
  std::set<std::string> keys;
  for (const auto& axis : s.grid) {
    if (axis.values.empty())
      throw config::ConfigError(locateKey(doc, "grid", axis.key), "grid." + axis.key,
                                "the grid axis has no values (an empty grid)");
    keys.insert(axis.key);
  }
  for (size_t i = 0; i < s.points.size(); ++i) {
    if (s.points[i].values.empty())
      failAt("points[" + std::to_string(i) + "]", "the point sets no key");
    for (const auto& kv : s.points[i].values) {
      if (std::any_of(s.grid.begin(), s.grid.end(),
                      [&](const GridAxis& a) { return a.key == kv.first; }))
        failAt("points[" + std::to_string(i) + "]",
               "key '" + kv.first + "' is both a grid axis and set by a point");
      keys.insert(kv.first);
    }
  }
  for (const auto& k : keys) {
    if (k == kScenarioParam && !s.scenarios.empty())
      throw config::ConfigError(s.key_locations.at(k), k,
                                "`scenario` names the run's scenario in a sweep with `scenarios:`; "
                                "it cannot also be a grid or point key");
    if (k == "planner.variant")
      throw config::ConfigError(locateKey(doc, "grid", k), "grid." + k,
                                "planner.variant is swept with `variants:`, not in the grid");
  }
  // Seeds.
  const auto& sr = s.seeds;
  if (sr.count && sr.last) failAt("seeds", "give either seeds.count or seeds.last, not both");
  if (!sr.count && !sr.last) failAt("seeds", "give seeds.count or seeds.last");
  if ((sr.count && *sr.count <= 0) || (sr.last && *sr.last < sr.first))
    failAt("seeds", "the seed range is empty");
  if (sr.first < 0) failAt("seeds.first", "seeds must be >= 0");
  // Variants.
  if (s.variants.empty()) failAt("variants", "the list of variants is empty");
  std::set<std::string> seen;
  for (size_t i = 0; i < s.variants.size(); ++i) {
    const auto& v = s.variants[i];
    const auto& all = plannerVariants();
    if (std::find(all.begin(), all.end(), v) == all.end()) {
      std::string hint = config::closestKey(v, all);
      std::string msg = "unknown variant '" + v + "'";
      if (!hint.empty()) msg += "; did you mean '" + hint + "'?";
      msg += " (variants: game, ignore, cautious, predict_then_plan, sumo)";
      failAt("variants[" + std::to_string(i) + "]", msg);
    }
    if (!seen.insert(v).second) failAt("variants[" + std::to_string(i) + "]", "duplicate variant");
  }
  for (size_t i = 0; i < s.set.size(); ++i) {
    if (s.set[i].find('=') == std::string::npos || s.set[i][0] == '=')
      failAt("set[" + std::to_string(i) + "]", "expected key.path=value");
  }
  // Grid keys against every base scenario (a dry parse), before any run starts.
  if (check) {
    std::vector<std::string> all(keys.begin(), keys.end());
    try {
      for (const auto& path : basePaths(s)) check(path, all);
    } catch (const config::ConfigError& e) {
      // Re-locate the error at the grid key in the sweep file when we can.
      for (const auto& k : all) {
        if (e.keyPath() != k) continue;
        const bool in_grid = std::any_of(s.grid.begin(), s.grid.end(),
                                         [&](const GridAxis& a) { return a.key == k; });
        throw config::ConfigError(
            in_grid ? locateKey(doc, "grid", k) : doc.locate(points, "points"),
            in_grid ? "grid." + k : "points", e.detail());
      }
      throw;
    }
  }
  return s;
}

}  // namespace

void checkKeysInBase(const std::string& base_path, const std::vector<std::string>& keys) {
  config::Document base = config::Document::fromFile(base_path);
  std::vector<std::string> leaves;
  leafPaths(base.root(), "", leaves);
  for (const auto& k : keys) {
    if (k.empty() || k.front() == '.' || k.back() == '.' || k.find("..") != std::string::npos)
      throw config::ConfigError("grid", k, "malformed key path '" + k + "'");
    const YAML::Node n = findNode(base.root(), k);
    if (!n.IsDefined() || n.IsMap()) {
      std::string msg = "unknown grid key '" + k + "': the base scenario " + base_path +
                        (n.IsDefined() ? " has a section there, not a value" : " has no such key");
      const std::string hint = config::closestKey(k, leaves);
      if (!hint.empty()) msg += "; did you mean '" + hint + "'?";
      throw config::ConfigError("grid", k, msg);
    }
  }
}

SweepSpec loadSweep(const std::string& path, const std::vector<std::string>& overrides,
                    const KeyCheck& check) {
  config::Document doc = config::Document::fromFile(path);
  for (const auto& o : overrides) doc.applyOverride(o);
  return parseDocument(doc, path, check);
}

SweepSpec parseSweep(const std::string& text, const std::string& origin,
                     const std::vector<std::string>& overrides, const KeyCheck& check) {
  config::Document doc = config::Document::fromString(text, origin);
  for (const auto& o : overrides) doc.applyOverride(o);
  return parseDocument(doc, origin, check);
}

std::string fnv1aHex(const std::string& text) {
  std::uint64_t h = 1469598103934665603ULL;
  for (unsigned char c : text) {
    h ^= c;
    h *= 1099511628211ULL;
  }
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

namespace {
using ParamSet = std::vector<std::pair<std::string, std::string>>;

// Parameter sets: the grid's cartesian product (last axis fastest), times every point.
std::vector<ParamSet> parameterSets(const SweepSpec& spec) {
  std::vector<ParamSet> sets{{}};
  for (const auto& axis : spec.grid) {
    std::vector<std::vector<std::pair<std::string, std::string>>> next;
    for (const auto& partial : sets) {
      for (const auto& value : axis.values) {
        auto p = partial;
        p.emplace_back(axis.key, value);
        next.push_back(std::move(p));
      }
    }
    sets = std::move(next);
  }
  if (!spec.points.empty()) {
    std::vector<std::vector<std::pair<std::string, std::string>>> next;
    for (const auto& partial : sets) {
      for (const auto& point : spec.points) {
        auto p = partial;
        p.insert(p.end(), point.values.begin(), point.values.end());
        next.push_back(std::move(p));
      }
    }
    sets = std::move(next);
  }
  return sets;
}
}  // namespace

namespace {

// The runs of one base scenario (`name` empty without `scenarios:`), appended to `runs`.
void expandScenario(const SweepSpec& spec, const std::string& name, const std::string& base_path,
                    std::vector<RunSpec>& runs, std::set<std::string>& keys) {
  const std::string base_text = readText(base_path);
  const std::int64_t count =
      spec.seeds.count ? *spec.seeds.count : (*spec.seeds.last - spec.seeds.first + 1);
  for (const auto& grid_params : parameterSets(spec)) {
    ParamSet params;
    if (!name.empty()) params.emplace_back(kScenarioParam, name);
    params.insert(params.end(), grid_params.begin(), grid_params.end());
    for (const auto& variant : spec.variants) {
      for (std::int64_t i = 0; i < count; ++i) {
        RunSpec r;
        r.index = runs.size();
        r.variant = variant;
        r.seed = spec.seeds.first + i;
        r.params = params;
        r.base_path = base_path;
        r.run_key = "variant=" + variant + ";seed=" + std::to_string(r.seed);
        std::string dir = variant;
        for (const auto& [k, v] : params) {
          r.run_key += ";" + k + "=" + v;
          dir += "__" + k + "=" + v;
        }
        dir += "__seed" + std::to_string(r.seed);
        r.dir_name = safeName(dir);
        if (r.dir_name.size() > 200) r.dir_name = r.dir_name.substr(0, 180) + "-" + fnv1aHex(dir);
        r.overrides = spec.set;
        for (const auto& [k, v] : grid_params) r.overrides.push_back(k + "=" + v);
        r.overrides.push_back("planner.variant=" + variant);
        std::string hashed = base_text;
        hashed += '\0';
        hashed += "seed=" + std::to_string(r.seed);
        for (const auto& o : r.overrides) {
          hashed += '\0';
          hashed += o;
        }
        r.config_hash = fnv1aHex(hashed);
        if (!keys.insert(r.run_key).second)
          throw config::ConfigError(
              spec.file, "points",
              "two runs have the same key '" + r.run_key + "' (a duplicated grid value or point?)");
        runs.push_back(std::move(r));
      }
    }
  }
}

// One parameter set and variant of one base scenario through `check`; an error naming a
// parameter is located at its key in the sweep file.
void checkOneRun(const SweepSpec& spec, const std::string& base_path, const ParamSet& params,
                 const std::string& variant, const RunConfigCheck& check) {
  std::vector<std::string> overrides = spec.set;
  for (const auto& [k, v] : params) overrides.push_back(k + "=" + v);
  overrides.push_back("planner.variant=" + variant);
  try {
    check(base_path, overrides);
  } catch (const config::ConfigError& e) {
    for (const auto& [k, v] : params) {
      const std::string& kp = e.keyPath();
      if (kp == k || kp.rfind(k + ".", 0) == 0 || k.rfind(kp + ".", 0) == 0) {
        const auto loc = spec.key_locations.find(k);
        throw config::ConfigError(loc != spec.key_locations.end() ? loc->second : spec.file, k,
                                  "invalid for the base scenario " + base_path + " (with " + k +
                                      "=" + v + "): " + e.what());
      }
    }
    throw config::ConfigError(
        spec.file, e.keyPath(),
        "the base scenario " + base_path + " rejects a run's overrides: " + e.what());
  }
}

}  // namespace

void checkRunConfigs(const SweepSpec& spec, const RunConfigCheck& check) {
  for (const auto& base_path : basePaths(spec)) {
    for (const auto& params : parameterSets(spec)) {
      for (const auto& variant : spec.variants)
        checkOneRun(spec, base_path, params, variant, check);
    }
  }
}

std::vector<RunSpec> expandRuns(const SweepSpec& spec) {
  std::vector<RunSpec> runs;
  std::set<std::string> keys;
  if (spec.scenarios.empty()) {
    expandScenario(spec, "", spec.base_path, runs, keys);
  } else {
    for (const auto& e : spec.scenarios) expandScenario(spec, e.name, e.path, runs, keys);
  }
  return runs;
}

std::string selfExecutable() {
  char buf[PATH_MAX];
  const ssize_t n = readlink("/proc/self/exe", buf, sizeof buf - 1);
  if (n <= 0) throw std::runtime_error("cannot resolve /proc/self/exe");
  buf[n] = '\0';
  return buf;
}

std::vector<std::string> workerArgv(const SweepSpec& spec, const RunSpec& run,
                                    const std::string& run_dir, const std::string& self_exe) {
  std::vector<std::string> argv;
  if (spec.command.empty()) {
    argv.push_back(self_exe);
  } else {
    argv = spec.command;
    // A relative program path with a slash is relative to the sweep file's folder.
    const std::string& prog = argv[0];
    if (prog.find('/') != std::string::npos && prog[0] != '/') {
      argv[0] = (fs::path(spec.file).parent_path() / prog).lexically_normal().string();
    }
  }
  argv.push_back("run");
  argv.insert(argv.end(), spec.run_args.begin(), spec.run_args.end());
  argv.push_back(run.base_path.empty() ? spec.base_path : run.base_path);
  argv.push_back("--seed");
  argv.push_back(std::to_string(run.seed));
  for (const auto& o : run.overrides) {
    argv.push_back("--set");
    argv.push_back(o);
  }
  argv.push_back("--out");
  argv.push_back(run_dir);
  return argv;
}

}  // namespace mhgame::sim
