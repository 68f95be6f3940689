#include "lisar/core/json_options.hpp"

#include <fstream>
#include <sstream>

namespace lisar {

void rejectUnknownKeys(const nlohmann::json& object, std::initializer_list<const char*> allowed,
                       const std::string& context) {
  if (!object.is_object()) throw Error(concat(context, ": expected a JSON object"));
  for (const auto& [key, value] : object.items()) {
    bool known = false;
    for (const char* name : allowed) known = known || key == name;
    if (!known) {
      std::string list;
      for (const char* name : allowed) list += (list.empty() ? "" : ", ") + std::string(name);
      throw Error(concat(context, ": unknown key '", key, "' (allowed: ", list, ")"));
    }
  }
}

nlohmann::json readJsonFile(const std::string& path) {
  std::ifstream file(path, std::ios::binary);
  if (!file) throw Error(concat(path, ": cannot open"));
  std::stringstream buffer;
  buffer << file.rdbuf();
  try {
    return nlohmann::json::parse(buffer.str());
  } catch (const nlohmann::json::parse_error& e) {
    throw Error(concat(path, ": invalid JSON at byte ", e.byte, ": ", e.what()));
  }
}

}  // namespace lisar
