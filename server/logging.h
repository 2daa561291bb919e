// The server's log: spdlog on stderr, one line per event, as text
// ("call method=Generate peer=ipv4:127.0.0.1:50522 name=\"ecore\" hexes=20376 ...") or, with
// --log-json, one JSON object per line ({"time": ..., "level": ..., "msg": ..., fields}).
#pragma once

#include <cstdint>
#include <initializer_list>
#include <string>
#include <string_view>
#include <variant>

namespace hexmesh::server {

enum class Level { kTrace, kDebug, kInfo, kWarn, kError, kOff };

// "trace", "debug", "info", "warn" (or "warning"), "error", "off"; false when unknown.
bool ParseLevel(std::string_view name, Level* level);

// Sets up the process-wide logger. Call once, before other threads log.
void InitLogging(Level level, bool json);

struct Field {
  Field(std::string_view k, std::string_view v) : key(k), value(std::string(v)) {}
  Field(std::string_view k, const char* v) : key(k), value(std::string(v)) {}
  Field(std::string_view k, const std::string& v) : key(k), value(v) {}
  Field(std::string_view k, double v) : key(k), value(v) {}
  Field(std::string_view k, std::int64_t v) : key(k), value(v) {}
  Field(std::string_view k, std::uint64_t v) : key(k), value(static_cast<std::int64_t>(v)) {}
  Field(std::string_view k, int v) : key(k), value(static_cast<std::int64_t>(v)) {}
  std::string_view key;
  std::variant<std::string, double, std::int64_t> value;
};

void Log(Level level, std::string_view message, std::initializer_list<Field> fields = {});
bool LogEnabled(Level level);

// JSON string escaping (quotes included).
std::string JsonQuote(std::string_view s);

}  // namespace hexmesh::server
