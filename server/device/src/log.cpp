// Structured log lines (log.hpp): escaping and one write(2) per line.
#include "ankle/device/log.hpp"

#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <ctime>

namespace ankle::daemon::log {
namespace {

bool plain(char c) {
  // Printable ASCII that cannot end a value or a line, nor open a quote.
  return c > ' ' && c < 0x7f && c != '"' && c != '=' && c != '\\';
}

const char* level_name(Level l) {
  switch (l) {
    case Level::info:
      return "info";
    case Level::warn:
      return "warn";
    case Level::error:
      return "error";
  }
  return "info";
}

std::string timestamp() {
  const auto now = std::chrono::system_clock::now();
  const std::time_t t = std::chrono::system_clock::to_time_t(now);
  const auto ms =
      std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()).count() % 1000;
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[40];
  const int n = std::snprintf(buf, sizeof(buf), "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ",
                              tm.tm_year + 1900, tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min,
                              tm.tm_sec, static_cast<int>(ms));
  return std::string(buf, n > 0 ? static_cast<std::size_t>(n) : 0);
}

}  // namespace

Field::Field(std::string_view k, double v) : key(k) {
  char buf[32];
  const int n = std::snprintf(buf, sizeof(buf), "%.6g", v);
  value.assign(buf, n > 0 ? static_cast<std::size_t>(n) : 0);
}

std::string escape(std::string_view value) {
  bool bare = !value.empty();
  for (const char c : value)
    bare = bare && plain(c);
  if (bare) return std::string(value);
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out;
  out.reserve(value.size() + 2);
  out.push_back('"');
  for (const char ch : value) {
    const auto c = static_cast<unsigned char>(ch);
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\r':
        out += "\\r";
        break;
      case '\t':
        out += "\\t";
        break;
      default:
        if (c < 0x20 || c >= 0x7f) {
          out += "\\x";
          out.push_back(kHex[c >> 4]);
          out.push_back(kHex[c & 0xf]);
        } else {
          out.push_back(static_cast<char>(c));
        }
    }
  }
  out.push_back('"');
  return out;
}

std::string format(Level level, std::string_view event, std::span<const Field> fields) {
  std::string line = "level=";
  line += level_name(level);
  line += " event=";
  line += escape(event);
  for (const Field& f : fields) {
    line.push_back(' ');
    line += f.key;
    line.push_back('=');
    line += escape(f.value);
  }
  return line;
}

void write(Level level, std::string_view event, std::span<const Field> fields) {
  const std::string line = "ts=" + timestamp() + " " + format(level, event, fields) + "\n";
  std::size_t done = 0;
  while (done < line.size()) {
    const ssize_t n = ::write(STDERR_FILENO, line.data() + done, line.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return;  // nowhere to log to: nothing better to do
    done += static_cast<std::size_t>(n);
  }
}

}  // namespace ankle::daemon::log
