#pragma once
// Strict JSON option reading: unknown keys and wrong types are errors naming the key.
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <string>

namespace lisar {

// Throws lisar::Error "<context>: unknown key 'x' (allowed: a, b, c)" for any key not allowed.
void rejectUnknownKeys(const nlohmann::json& object, std::initializer_list<const char*> allowed,
                       const std::string& context);

// Reads key into value when present; a type mismatch is an error naming the key.
template <class T>
bool readOptional(const nlohmann::json& object, const char* key, T& value,
                  const std::string& context);

// Parses a JSON file; syntax errors name the file and byte position. Duplicate keys in one
// object are errors naming the key path (nlohmann would keep the last silently), and a number
// beyond double (1e309) is an error, never a raw library message.
nlohmann::json readJsonFile(const std::string& path);
// The same for text; `context` (a file name) starts every error message.
nlohmann::json parseJsonStrict(const std::string& text, const std::string& context);

// A library exception's message without nlohmann's "[json.exception.type_error.302] " prefix.
std::string jsonErrorText(const std::exception& e);

}  // namespace lisar

#include "lisar/core/json_options_impl.hpp"
