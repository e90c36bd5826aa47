// Config loader: every error names the file, line and column, the key path, what was expected,
// and (for unknown keys) the closest valid key; --set overrides go through the same checks.
#include "common/config.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>

namespace mhgame::config {
namespace {

enum class Mode { kFast, kSafe };

struct Inner {
  int iterations = 10;
  double tolerance = 1e-6;
};
template <class V>
void describe(V& v, Inner& c) {
  v("iterations", c.iterations, Range<int>{1, 1000});
  v("tolerance", c.tolerance, Above<double>{0.0});
}

struct Item {
  std::string name;
  double weight = 1.0;
};
template <class V>
void describe(V& v, Item& c) {
  v("name", c.name, NoCheck{}, Need::kRequired);
  v("weight", c.weight, Range<double>{0.0, 10.0});
}

struct Root {
  std::string title = "x";
  bool verbose = false;
  Mode mode = Mode::kFast;
  std::vector<double> state{0, 0};
  std::map<std::string, double> p;
  Inner solver;
  std::vector<Item> items;
};
template <class V>
void describe(V& v, Root& c) {
  v("title", c.title, NoCheck{}, Need::kRequired);
  v("verbose", c.verbose);
  v("mode", c.mode, OneOf<Mode>{{{"fast", Mode::kFast}, {"safe", Mode::kSafe}}});
  v("state", c.state, 2);
  v("p", c.p, Range<double>{0.0, 1.0});
  v.section("solver", c.solver);
  v.list("items", c.items);
}

Root parse(const std::string& text, const std::vector<std::string>& overrides = {}) {
  Document doc = Document::fromString(text, "test.yaml");
  for (const auto& o : overrides) doc.applyOverride(o);
  Root r;
  read(doc, r);
  return r;
}

TEST(Config, ReadsValuesAndKeepsDefaults) {
  Root r = parse("title: hello\nsolver:\n  iterations: 42\nitems:\n  - name: a\n    weight: 2\n");
  EXPECT_EQ(r.title, "hello");
  EXPECT_EQ(r.solver.iterations, 42);
  EXPECT_DOUBLE_EQ(r.solver.tolerance, 1e-6);
  ASSERT_EQ(r.items.size(), 1u);
  EXPECT_DOUBLE_EQ(r.items[0].weight, 2.0);
  EXPECT_EQ(r.mode, Mode::kFast);
}

TEST(Config, OverridesChangeValuesAndCreateSections) {
  Root r = parse("title: hello\n",
                 {"solver.iterations=7", "p.fast=0.66", "mode=safe", "state=[1.5, 2]"});
  EXPECT_EQ(r.solver.iterations, 7);
  EXPECT_DOUBLE_EQ(r.p.at("fast"), 0.66);
  EXPECT_EQ(r.mode, Mode::kSafe);
  EXPECT_DOUBLE_EQ(r.state[0], 1.5);
}

TEST(Config, EffectiveConfigRoundTrips) {
  Root r = parse("title: hello\np: {a: 0.25}\nitems:\n  - name: b\n", {"solver.tolerance=1e-9"});
  Root again = parse(toYaml(r));
  EXPECT_EQ(again.title, "hello");
  EXPECT_DOUBLE_EQ(again.solver.tolerance, 1e-9);
  EXPECT_DOUBLE_EQ(again.p.at("a"), 0.25);
  EXPECT_EQ(again.items.at(0).name, "b");
  EXPECT_EQ(toYaml(again), toYaml(r));
}

// A table of bad inputs: each error must carry the location, the key path and the expectation.
struct BadCase {
  const char* label;
  std::string text;
  std::vector<std::string> overrides;
  std::string location;            // expected location prefix
  std::string key_path;            // expected key path
  std::vector<std::string> parts;  // substrings the message must contain
};

void PrintTo(const BadCase& c, std::ostream* os) {
  *os << c.label;
}

class ConfigErrors : public ::testing::TestWithParam<BadCase> {};

TEST_P(ConfigErrors, NameFileLineKeyAndExpectation) {
  const BadCase& c = GetParam();
  try {
    parse(c.text, c.overrides);
    FAIL() << "no error for " << c.label;
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.location(), c.location) << e.what();
    EXPECT_EQ(e.keyPath(), c.key_path) << e.what();
    for (const auto& part : c.parts)
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos)
          << "missing '" << part << "' in: " << e.what();
  }
}

INSTANTIATE_TEST_SUITE_P(
    Table, ConfigErrors,
    ::testing::Values(
        BadCase{"unknown key",
                "title: a\nsolver:\n  iteratons: 3\n",
                {},
                "test.yaml:3:3",
                "solver.iteratons",
                {"unknown key", "did you mean 'iterations'", "tolerance"}},
        BadCase{"unknown top key",
                "title: a\nverbos: true\n",
                {},
                "test.yaml:2:1",
                "verbos",
                {"did you mean 'verbose'"}},
        BadCase{"wrong type",
                "title: a\nsolver:\n  iterations: many\n",
                {},
                "test.yaml:3:15",
                "solver.iterations",
                {"expected an integer", "got 'many'"}},
        BadCase{"float for int",
                "title: a\nsolver:\n  iterations: 2.5\n",
                {},
                "test.yaml:3:15",
                "solver.iterations",
                {"expected an integer"}},
        BadCase{"out of range",
                "title: a\nsolver:\n  iterations: 0\n",
                {},
                "test.yaml:3:15",
                "solver.iterations",
                {"[1, 1000]", "got '0'"}},
        BadCase{"not positive",
                "title: a\nsolver: {tolerance: -1}\n",
                {},
                "test.yaml:2:21",
                "solver.tolerance",
                {"> 0"}},
        BadCase{"nan",
                "title: a\nsolver: {tolerance: .nan}\n",
                {},
                "test.yaml:2:21",
                "solver.tolerance",
                {"finite"}},
        BadCase{"missing required",
                "verbose: true\n",
                {},
                "test.yaml:1:1",
                "title",
                {"missing required key"}},
        BadCase{"missing required in list",
                "title: a\nitems:\n  - weight: 1\n",
                {},
                "test.yaml:3:5",
                "items[0].name",
                {"missing required key"}},
        BadCase{"bad enum",
                "title: a\nmode: fsat\n",
                {},
                "test.yaml:2:7",
                "mode",
                {"one of fast, safe", "did you mean 'fast'"}},
        BadCase{
            "bad bool", "title: a\nverbose: maybe\n", {}, "test.yaml:2:10", "verbose", {"boolean"}},
        BadCase{"list length",
                "title: a\nstate: [1, 2, 3]\n",
                {},
                "test.yaml:2:8",
                "state",
                {"a list of 2 numbers"}},
        BadCase{
            "section not map", "title: a\nsolver: 3\n", {}, "test.yaml:2:9", "solver", {"a map"}},
        BadCase{"map value range",
                "title: a\np: {fast: 1.5}\n",
                {},
                "test.yaml:2:11",
                "p.fast",
                {"[0, 1]"}},
        BadCase{"syntax error", "title: [a\n", {}, "test.yaml:2:1", "", {"YAML syntax error"}},
        BadCase{"override unknown key",
                "title: a\n",
                {"solver.iters=3"},
                "--set solver.iters=3",
                "solver.iters",
                {"unknown key", "did you mean 'iterations'"}},
        BadCase{"override bad value",
                "title: a\n",
                {"solver.iterations=-2"},
                "--set solver.iterations=-2",
                "solver.iterations",
                {"[1, 1000]"}},
        BadCase{"override malformed",
                "title: a\n",
                {"solver.iterations"},
                "--set solver.iterations",
                "",
                {"key.path=value"}},
        BadCase{"override into scalar",
                "title: a\n",
                {"title.x=1"},
                "--set title.x=1",
                "title",
                {"not a section"}}),
    [](const ::testing::TestParamInfo<BadCase>& param_info) {
      std::string s = param_info.param.label;
      for (char& ch : s)
        if (!isalnum(static_cast<unsigned char>(ch))) ch = '_';
      return s;
    });

TEST(Config, MissingFileNamesIt) {
  try {
    load<Root>("/nonexistent/dir/x.yaml");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/dir/x.yaml"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("cannot open"), std::string::npos);
  }
}

// A message of the ConfigError that `f` throws ("" if it throws none).
template <class F>
std::string errorOf(F&& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(Config, DuplicateKeyIsAnErrorNamingBothLines) {
  // yaml-cpp keeps the first of two equal keys; a config must not silently drop the second.
  const std::string top = errorOf([] { parse("title: a\nverbose: true\ntitle: b\n"); });
  EXPECT_NE(top.find("test.yaml:3:1"), std::string::npos) << top;
  EXPECT_NE(top.find("duplicate key"), std::string::npos) << top;
  EXPECT_NE(top.find("line 1"), std::string::npos) << top;
  const std::string nested =
      errorOf([] { parse("title: a\nsolver:\n  iterations: 5\n  iterations: 7\n"); });
  EXPECT_NE(nested.find("test.yaml:4:3: solver.iterations: duplicate key"), std::string::npos)
      << nested;
  EXPECT_NE(nested.find("line 3"), std::string::npos) << nested;
  const std::string section =
      errorOf([] { parse("title: a\nsolver: {iterations: 5}\nsolver: {tolerance: 1}\n"); });
  EXPECT_NE(section.find("test.yaml:3:1: solver: duplicate key"), std::string::npos) << section;
  const std::string in_list =
      errorOf([] { parse("title: a\nitems:\n  - {name: x}\n  - {name: x, name: y}\n"); });
  EXPECT_NE(in_list.find("items[1].name: duplicate key"), std::string::npos) << in_list;
  // The same key in two different mappings is not a duplicate.
  EXPECT_EQ(errorOf([] { parse("title: a\nitems:\n  - {name: x}\n  - {name: y}\n"); }), "");
}

TEST(Config, DeepNestingIsAClearError) {
  const std::string text = "title: " + std::string(5000, '[') + std::string(5000, ']') + "\n";
  const std::string e = errorOf([&] { parse(text); });
  EXPECT_NE(e.find("test.yaml"), std::string::npos) << e.substr(0, 200);
  const std::string deep =
      "title: a\nstate: " + std::string(100, '[') + std::string(100, ']') + "\n";
  const std::string e2 = errorOf([&] { parse(deep); });
  EXPECT_NE(e2.find("nesting deeper than"), std::string::npos) << e2.substr(0, 200);
}

TEST(Config, AnUnknownSectionMadeByASetBlamesTheSet) {
  const std::string e = errorOf([] { parse("title: a\n", {"foo.bar=1"}); });
  EXPECT_EQ(e.rfind("--set foo.bar=1: foo: unknown key", 0), 0u) << e;
  // A section written in the file is still located there.
  const std::string f = errorOf([] { parse("title: a\nfoo: {bar: 1}\n", {"foo.baz=2"}); });
  EXPECT_EQ(f.rfind("test.yaml:2:1: foo: unknown key", 0), 0u) << f;
}

TEST(Config, ADirectoryOrADeviceIsNotAConfig) {
  const std::string dir = errorOf([] { load<Root>("/tmp"); });
  EXPECT_NE(dir.find("/tmp: is a directory"), std::string::npos) << dir;
  const std::string dev = errorOf([] { load<Root>("/dev/zero"); });
  EXPECT_NE(dev.find("/dev/zero: is not a regular file"), std::string::npos) << dev;
}

TEST(Config, AnOversizedFileIsRefused) {
  const std::string path = ::testing::TempDir() + "/mhgame-big-config.yaml";
  {
    std::ofstream out(path);
    out << "title: a\n# " << std::string(17u << 20, 'x') << "\n";
  }
  const std::string e = errorOf([&] { load<Root>(path); });
  EXPECT_NE(e.find("a config file is at most"), std::string::npos) << e;
  std::remove(path.c_str());
}

TEST(Config, NodeAtFindsNestedKeysAndReportsMissingOnes) {
  Document doc = Document::fromString("a:\n  b: [1, {c: 2}]\n", "t.yaml");
  EXPECT_EQ(doc.nodeAt("a.b[1].c").as<int>(), 2);
  EXPECT_EQ(doc.locate(doc.nodeAt("a.b[1].c"), "a.b[1].c"), "t.yaml:2:14");
  EXPECT_FALSE(doc.nodeAt("a.x").IsDefined());
  EXPECT_FALSE(doc.nodeAt("a.b[5]").IsDefined());
  EXPECT_FALSE(doc.nodeAt("a.b[1].z").IsDefined());
}

TEST(Config, ClosestKeyOnlyForPlausibleTypos) {
  EXPECT_EQ(closestKey("iteratons", {"iterations", "tolerance"}), "iterations");
  EXPECT_EQ(closestKey("zzzzzzzzzz", {"iterations", "tolerance"}), "");
  EXPECT_EQ(editDistance("kitten", "sitting"), 3u);
}

}  // namespace
}  // namespace mhgame::config
