// Config fuzzing: random mutations of every shipped scene and scenario config (a value of
// another type or out of range, a duplicated, deleted or misspelt key, a truncation, stray
// bytes) must each load or fail with a configuration error that names a key or a line: the
// loaders' part of "exit 0 or 2, never 1 or a signal". The mutations come from a fixed seed, so
// a failing case is reproducible; the test prints its text.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <regex>
#include <sstream>

#include "app/scene_config.hpp"
#include "common/config.hpp"
#include "sim/scenario_config.hpp"
#include "sim/sim_error.hpp"
#include "tests/app/run_binary.hpp"

namespace mhgame::app {
namespace {

namespace fs = std::filesystem;

std::vector<std::string> splitLines(const std::string& text) {
  std::vector<std::string> lines;
  std::stringstream ss(text);
  std::string l;
  while (std::getline(ss, l)) lines.push_back(l);
  return lines;
}

std::string joinLines(const std::vector<std::string>& lines) {
  std::string s;
  for (const auto& l : lines) s += l + "\n";
  return s;
}

// One random mutation of a YAML text.
std::string mutate(const std::string& text, std::mt19937& rng) {
  static const std::vector<std::string> kValues = {
      "abc", "[1, 2]", "{a: 1}", "-1e300", "1e300", ".nan", ".inf", "-3",
      "0",   "~",      "''",     "true",   "[]",    "{}",   "7.5",  "\"1; rm -rf /\""};
  auto lines = splitLines(text);
  auto pick = [&](size_t n) { return std::uniform_int_distribution<size_t>(0, n - 1)(rng); };
  // Lines with a "key: value" (not comments).
  std::vector<size_t> keyed;
  for (size_t i = 0; i < lines.size(); ++i) {
    const auto c = lines[i].find(':');
    const auto h = lines[i].find('#');
    if (c != std::string::npos && (h == std::string::npos || h > c)) keyed.push_back(i);
  }
  if (keyed.empty()) return text.substr(0, text.size() / 2);
  const size_t li = keyed[pick(keyed.size())];
  std::string& line = lines[li];
  const size_t colon = line.find(':');
  switch (pick(7)) {
    case 0:  // another value (type or range)
      line = line.substr(0, colon + 1) + " " + kValues[pick(kValues.size())];
      break;
    case 1:  // a key written twice
      lines.insert(lines.begin() + static_cast<long>(li) + 1, line);
      break;
    case 2:  // a key deleted
      lines.erase(lines.begin() + static_cast<long>(li));
      break;
    case 3: {  // a misspelt key: one letter of the key changed
      const size_t start = line.find_first_not_of(" -");
      if (start < colon) line[start + pick(colon - start)] = 'q';
      break;
    }
    case 4:  // truncated at a random byte
      return text.substr(0, pick(text.size()));
    case 5:  // stray bytes in a line
      line.insert(pick(line.size() + 1), std::string("\x01{[\"\xff", 1 + pick(4)));
      break;
    default:  // a value that is a list where a scalar was expected, or the other way round
      line = line.substr(0, colon + 1) + " [" + line.substr(colon + 1) + ", x]";
      break;
  }
  return joinLines(lines);
}

// The error of a config load, as the command line would classify it: "" if it loaded, else
// the message; fails the test for an error that would exit 1 or names no key and no line.
template <class Load>
void expectLoadsOrNamesTheProblem(Load&& load, const std::string& text, const std::string& what) {
  static const std::regex kLine(":[0-9]+(:[0-9]+)?: ");
  try {
    load();
  } catch (const config::ConfigError& e) {
    const std::string m = e.what();
    EXPECT_TRUE(!e.keyPath().empty() || std::regex_search(m, kLine))
        << what << ": names no key and no line: " << m << "\n--- text:\n"
        << text;
  } catch (const sim::SimError& e) {
    EXPECT_EQ(e.exitCode(), 2) << what << ": " << e.what() << "\n--- text:\n" << text;
  } catch (const std::exception& e) {
    ADD_FAILURE() << what << ": would exit 1 with: " << e.what() << "\n--- text:\n" << text;
  }
}

std::string readText(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::vector<fs::path> configsIn(const std::string& dir) {
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(std::string(MHGAME_SOURCE_DIR) + "/" + dir))
    if (e.path().extension() == ".yaml") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  return files;
}

constexpr int kCasesPerFile = 60;

TEST(ConfigFuzz, MutatedSceneConfigsLoadOrNameTheProblem) {
  std::mt19937 rng(20261223);
  int cases = 0;
  for (const auto& file : configsIn("configs/paper")) {
    const std::string text = readText(file);
    for (int k = 0; k < kCasesPerFile; ++k, ++cases) {
      const std::string m = mutate(text, rng);
      expectLoadsOrNamesTheProblem([&] { parseScene(m, file.string(), {}); }, m,
                                   file.filename().string() + " case " + std::to_string(k));
    }
  }
  EXPECT_GE(cases, 5 * kCasesPerFile);
}

TEST(ConfigFuzz, MutatedScenarioConfigsLoadOrNameTheProblem) {
  std::mt19937 rng(1223);
  const testing::ScopedTempDir tmp("config-fuzz");
  int cases = 0;
  for (const auto& file : configsIn("configs/sumo")) {
    const std::string text = readText(file);
    for (int k = 0; k < kCasesPerFile; ++k, ++cases) {
      const std::string m = mutate(text, rng);
      const std::string path = tmp.path() + "/" + file.filename().string();
      std::ofstream(path) << m;
      expectLoadsOrNamesTheProblem([&] { sim::loadScenario(path, {}); }, m,
                                   file.filename().string() + " case " + std::to_string(k));
    }
  }
  EXPECT_GE(cases, 3 * kCasesPerFile);
}

// A few of the mutations through the binary: exit 0 or 2 (never 1 or a signal), and a
// configuration error on stderr names a key or a line.
TEST(ConfigFuzz, TheBinaryExitsWithZeroOrTwo) {
  std::mt19937 rng(7);
  const testing::ScopedTempDir tmp("config-fuzz-bin");
  const std::string text = readText(std::string(MHGAME_SOURCE_DIR) + "/configs/paper/passing.yaml");
  for (int k = 0; k < 12; ++k) {
    const std::string m = mutate(text, rng);
    const std::string path = tmp.path() + "/case.yaml";
    std::ofstream(path) << m;
    const auto r = testing::runMhgame("solve " + path + " --out " + tmp.path() + "/out");
    EXPECT_TRUE(r.code == 0 || r.code == 2) << "exit " << r.code << ": " << r.err << "\n" << m;
    if (r.code == 2) {
      EXPECT_NE(r.err.find("configuration error"), std::string::npos) << r.err << "\n" << m;
    }
  }
}

}  // namespace
}  // namespace mhgame::app
