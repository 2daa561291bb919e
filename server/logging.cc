#include "server/logging.h"

#include <cstdio>
#include <memory>

#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>

namespace hexmesh::server {
namespace {

bool g_json = false;
std::shared_ptr<spdlog::logger> g_logger;

spdlog::level::level_enum ToSpd(Level level) {
  switch (level) {
    case Level::kTrace: return spdlog::level::trace;
    case Level::kDebug: return spdlog::level::debug;
    case Level::kInfo: return spdlog::level::info;
    case Level::kWarn: return spdlog::level::warn;
    case Level::kError: return spdlog::level::err;
    case Level::kOff: return spdlog::level::off;
  }
  return spdlog::level::info;
}

spdlog::logger& Logger() {
  if (!g_logger) InitLogging(Level::kInfo, false);
  return *g_logger;
}

// A text value: bare when it is a plain token, JSON-quoted otherwise.
std::string TextValue(const std::string& s) {
  bool plain = !s.empty();
  for (char c : s) {
    if (c == ' ' || c == '"' || c == '=' || c == '\\' || static_cast<unsigned char>(c) < 0x20) plain = false;
  }
  return plain ? s : JsonQuote(s);
}

std::string Number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

}  // namespace

bool ParseLevel(std::string_view name, Level* level) {
  if (name == "trace") *level = Level::kTrace;
  else if (name == "debug") *level = Level::kDebug;
  else if (name == "info") *level = Level::kInfo;
  else if (name == "warn" || name == "warning") *level = Level::kWarn;
  else if (name == "error") *level = Level::kError;
  else if (name == "off") *level = Level::kOff;
  else return false;
  return true;
}

void InitLogging(Level level, bool json) {
  g_json = json;
  auto sink = std::make_shared<spdlog::sinks::stderr_sink_mt>();
  g_logger = std::make_shared<spdlog::logger>("hexmesh-server", sink);
  if (json)
    g_logger->set_pattern(R"({"time":"%Y-%m-%dT%H:%M:%S.%e%z","level":"%l",%v})");
  else
    g_logger->set_pattern("%Y-%m-%d %H:%M:%S.%e %l %v");
  g_logger->set_level(ToSpd(level));
  g_logger->flush_on(spdlog::level::trace);  // one line per event, never held back
}

bool LogEnabled(Level level) { return Logger().should_log(ToSpd(level)); }

void Log(Level level, std::string_view message, std::initializer_list<Field> fields) {
  spdlog::logger& logger = Logger();
  if (!logger.should_log(ToSpd(level))) return;
  std::string line;
  if (g_json) {
    line = "\"msg\":" + JsonQuote(message);
    for (const Field& f : fields) {
      line += ",";
      line += JsonQuote(f.key);
      line += ":";
      if (const auto* s = std::get_if<std::string>(&f.value)) line += JsonQuote(*s);
      else if (const auto* d = std::get_if<double>(&f.value)) line += Number(*d);
      else line += std::to_string(std::get<std::int64_t>(f.value));
    }
  } else {
    line = std::string(message);
    for (const Field& f : fields) {
      line += " ";
      line += f.key;
      line += "=";
      if (const auto* s = std::get_if<std::string>(&f.value)) line += TextValue(*s);
      else if (const auto* d = std::get_if<double>(&f.value)) line += Number(*d);
      else line += std::to_string(std::get<std::int64_t>(f.value));
    }
  }
  logger.log(ToSpd(level), "{}", line);
}

std::string JsonQuote(std::string_view s) {
  std::string out = "\"";
  for (char c : s) {
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\r': out += "\\r"; break;
      case '\t': out += "\\t"; break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", c);
          out += buf;
        } else {
          out += c;
        }
    }
  }
  out += "\"";
  return out;
}

}  // namespace hexmesh::server
