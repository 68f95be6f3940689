// libFuzzer target for the scene and sensor JSON (issue 20): every input must parse and validate
// or fail with lisar::Error; a library exception (nlohmann's type_error, out_of_range, ...), a
// crash or a sanitizer report is a bug. The input is read as a scene file (strict parse,
// duplicate keys, defaults merged, every value by type and range, presets, acquisition) and as a
// sensor file. Run: build-fuzz/fuzz/fuzz_scene_json fuzz/corpus/scene -rss_limit_mb=512
#include <cstddef>
#include <cstdint>
#include <string>

#include "lisar/core/error.hpp"
#include "lisar/core/json_options.hpp"
#include "lisar/pipeline/acquisition.hpp"
#include "lisar/pipeline/pipeline.hpp"
#include "lisar/pipeline/scene_check.hpp"
#include "lisar/simulate/sensor.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  nlohmann::json user;
  try {
    user = lisar::parseJsonStrict(text, "scene.json");
  } catch (const lisar::Error&) {
    return 0;  // malformed JSON, duplicate keys, overflow: expected
  }
  try {
    lisar::parseSensor(user, "sensor.json");
  } catch (const lisar::Error&) {
  }
  if (!user.is_object()) return 0;
  try {
    // The merge of `lisar run` is strict about unknown keys; merge_patch reaches the validation
    // with any key and type the fuzzer makes.
    nlohmann::json scene = lisar::pipeline::defaultScene();
    scene.merge_patch(user);
    lisar::pipeline::validateScene(scene);
    lisar::pipeline::applyQualityPreset(scene, user);
    lisar::pipeline::parseAcquisition(scene["acquisition"], scene["sensor"]);
  } catch (const lisar::Error&) {
  }
  return 0;
}
