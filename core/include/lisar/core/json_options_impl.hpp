#pragma once
#include "lisar/core/error.hpp"

namespace lisar {

template <class T>
bool readOptional(const nlohmann::json& object, const char* key, T& value,
                  const std::string& context) {
  auto it = object.find(key);
  if (it == object.end()) return false;
  try {
    value = it->template get<T>();
  } catch (const nlohmann::json::exception& e) {
    throw Error(concat(context, ": key '", key, "': wrong type (", it->type_name(), ")"));
  }
  return true;
}

}  // namespace lisar
