#include "lisar/core/json_options.hpp"

#include <fstream>
#include <set>
#include <sstream>
#include <vector>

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

std::string jsonErrorText(const std::exception& e) {
  std::string text = e.what();
  if (text.rfind("[json.exception.", 0) == 0)
    if (const auto end = text.find("] "); end != std::string::npos) text.erase(0, end + 2);
  return text;
}

nlohmann::json parseJsonStrict(const std::string& text, const std::string& context) {
  // The keys seen in each open object (arrays open a level without keys) and the key path.
  struct Level {
    std::set<std::string> keys;
    std::string key;
  };
  std::vector<Level> open;
  auto path = [&] {
    std::string p;
    for (const Level& l : open)
      if (!l.key.empty()) p += (p.empty() ? "" : ".") + l.key;
    return p;
  };
  using Event = nlohmann::json::parse_event_t;
  const nlohmann::json::parser_callback_t check = [&](int, Event event, nlohmann::json& parsed) {
    switch (event) {
      case Event::object_start:
      case Event::array_start:
        open.push_back({});
        break;
      case Event::object_end:
      case Event::array_end:
        if (!open.empty()) open.pop_back();
        break;
      case Event::key: {
        Level& level = open.back();
        const std::string key = parsed.get<std::string>();
        level.key = key;
        if (!level.keys.insert(key).second)
          throw Error(concat(context, ": duplicate key '", path(), "' (each key once per object)"));
        break;
      }
      case Event::value:
        break;
    }
    return true;
  };
  try {
    return nlohmann::json::parse(text, check);
  } catch (const nlohmann::json::parse_error& e) {
    throw Error(concat(context, ": invalid JSON at byte ", e.byte, ": ", jsonErrorText(e)));
  } catch (const nlohmann::json::exception& e) {
    throw Error(concat(context, ": invalid JSON: ", jsonErrorText(e)));
  }
}

nlohmann::json readJsonFile(const std::string& path) {
  std::ifstream file(path, std::ios::binary);
  if (!file) throw Error(concat(path, ": cannot open"));
  std::stringstream buffer;
  buffer << file.rdbuf();
  return parseJsonStrict(buffer.str(), path);
}

}  // namespace lisar
