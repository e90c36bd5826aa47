#pragma once
// The ego's trajectory as `mhgame replay` fingerprints it: the canonical text of the ego state
// columns of steps.csv, its SHA-256, and the first step where two trajectories diverge.
//
// Canonical text (also the content of a golden `NAME.trajectory.csv`): the header line
// "t,s,d,v_s,v_d\n", then one line per row of steps.csv (every SUMO step after the ego's
// insertion, in order) with the columns t, s, d, v_s, v_d, each parsed as a double and printed
// with printf "%.6f" (round to nearest 1e-6; "-0.000000" is written "0.000000"), separated by ','
// and ended by '\n'. The trajectory hash is the SHA-256 of that text, as 64 lower-case hex digits:
// `sha256sum NAME.trajectory.csv` reproduces it.
#include <array>
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

namespace mhgame::sim {

/// SHA-256 of `data`, as 64 lower-case hex digits (FIPS 180-4).
std::string sha256Hex(const std::string& data);

/// One step of the ego's trajectory, rounded to 1e-6.
struct TrajectoryRow {
  std::array<double, 5> v{};  ///< t, s, d, v_s, v_d (the rounded values)
  std::string text;           ///< the canonical line, without the '\n'
};

inline constexpr const char* kTrajectoryHeader = "t,s,d,v_s,v_d";

/// The canonical line of one step: the five values rounded to 1e-6.
TrajectoryRow canonicalRow(const std::array<double, 5>& values);

/// Reads the ego's trajectory from a run's steps.csv (columns found by name in its header).
/// Throws std::runtime_error naming the file and line for a missing file or a malformed row.
std::vector<TrajectoryRow> readStepsTrajectory(const std::string& steps_csv);

/// Reads a golden `NAME.trajectory.csv` (the canonical text). Throws std::runtime_error.
std::vector<TrajectoryRow> readCanonicalTrajectory(const std::string& path);

/// The canonical text (header and every row).
std::string canonicalText(const std::vector<TrajectoryRow>& rows);

/// Index of the first row that differs (or the length of the shorter trajectory if one is a
/// prefix of the other); nullopt if they are identical.
std::optional<std::size_t> firstDivergence(const std::vector<TrajectoryRow>& golden,
                                           const std::vector<TrajectoryRow>& now);

}  // namespace mhgame::sim
