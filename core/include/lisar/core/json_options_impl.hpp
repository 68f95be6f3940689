#pragma once
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <type_traits>

#include "lisar/core/error.hpp"

namespace lisar {

namespace detail {
// The JSON value as T without nlohmann's silent conversions (-1 to 2^64 - 1, 2.5 to 2):
// throws "<what>: wrong type (...)" on a wrong type, "expected an integer" or a range on an integer
template <class T>
T strictJsonValue(const nlohmann::json& v, const std::string& what) {
  if constexpr (std::is_same_v<T, bool>) {
    if (!v.is_boolean()) throw Error(concat(what, ": wrong type (", v.type_name(), ")"));
    return v.get<bool>();
  } else if constexpr (std::is_integral_v<T>) {
    if (!v.is_number_integer())
      throw Error(concat(what, ": expected an integer (got ", v.dump(), ")"));
    if (v.is_number_unsigned()) {
      const auto u = v.get<std::uint64_t>();
      if (u > static_cast<std::uint64_t>(std::numeric_limits<T>::max()))
        throw Error(concat(what, ": must be <= ", std::numeric_limits<T>::max(), " (got ", u, ")"));
      return static_cast<T>(u);
    }
    const auto i = v.get<std::int64_t>();
    if constexpr (std::is_unsigned_v<T>) {
      if (i < 0) throw Error(concat(what, ": must be >= 0 (got ", i, ")"));
      if (static_cast<std::uint64_t>(i) > static_cast<std::uint64_t>(std::numeric_limits<T>::max()))
        throw Error(concat(what, ": must be <= ", std::numeric_limits<T>::max(), " (got ", i, ")"));
    } else {
      if (i < static_cast<std::int64_t>(std::numeric_limits<T>::min()) ||
          i > static_cast<std::int64_t>(std::numeric_limits<T>::max()))
        throw Error(concat(what, ": must be in ", std::numeric_limits<T>::min(), "..",
                           std::numeric_limits<T>::max(), " (got ", i, ")"));
    }
    return static_cast<T>(i);
  } else if constexpr (std::is_floating_point_v<T>) {
    if (!v.is_number()) throw Error(concat(what, ": wrong type (", v.type_name(), ")"));
    const T x = v.get<T>();
    if (!std::isfinite(x)) throw Error(concat(what, ": must be finite (got ", v.dump(), ")"));
    return x;
  } else if constexpr (std::is_same_v<T, std::string>) {
    if (!v.is_string()) throw Error(concat(what, ": wrong type (", v.type_name(), ")"));
    return v.get<std::string>();
  } else {
    try {
      return v.get<T>();
    } catch (const nlohmann::json::exception&) {
      throw Error(concat(what, ": wrong type (", v.type_name(), ")"));
    }
  }
}
}  // namespace detail

template <class T>
bool readOptional(const nlohmann::json& object, const char* key, T& value,
                  const std::string& context) {
  auto it = object.find(key);
  if (it == object.end()) return false;
  value = detail::strictJsonValue<T>(*it, concat(context, ": key '", key, "'"));
  return true;
}

}  // namespace lisar
