#pragma once
// A planner scene as JSON, exactly (doubles round-trip; infinite bounds are null): recorded by
// `mhgame run` with episode.record_scenes (scenes.jsonl, one replan per line) and re-solved by
// `mhgame bench scenes`, so that solver changes can be compared on the same problems without
// the closed loop's feedback.
#include <nlohmann/json.hpp>

#include "planner/multi_hypothesis.hpp"

namespace mhgame::sim {

nlohmann::json sceneToJson(const planner::MultiHypothesisScene& scene);
/// Throws std::runtime_error naming the field on a malformed scene.
planner::MultiHypothesisScene sceneFromJson(const nlohmann::json& j);

}  // namespace mhgame::sim
