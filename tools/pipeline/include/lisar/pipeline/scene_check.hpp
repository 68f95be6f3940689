#pragma once
// Every value of a scene checked by type and range before any stage runs, whether the run uses
// it or not, with one line naming the key path: "roughness.min_points: must be >= 1 (got -1)".
// nlohmann's own conversions would wrap -1 to 2^64 - 1 and truncate 2.5 to 2.
#include <nlohmann/json.hpp>

namespace lisar::pipeline {

// `scene` is the merged scene (defaults + the user's file). Throws lisar::Error.
void validateScene(const nlohmann::json& scene);

}  // namespace lisar::pipeline
