// The daemon's log: one line per event on stderr, as key=value pairs (logfmt), so that a
// journal or a log shipper can parse it and no client-supplied text can start a line or forge
// a field: values with anything but plain printable ASCII are quoted, and quotes, backslashes,
// control characters and non-ASCII bytes are escaped (\n, \", \\, \xHH).
//   ts=2024-05-01T12:00:00.123Z level=warn event=estop remote=127.0.0.1 user=admin
#pragma once

#include <concepts>
#include <cstdint>
#include <initializer_list>
#include <span>
#include <string>
#include <string_view>

namespace ankle::daemon::log {

enum class Level { info, warn, error };

/// One key=value pair. Keys are the code's own (lower case, digits, '_'); values anything.
struct Field {
  Field(std::string_view k, std::string_view v) : key(k), value(v) {}
  Field(std::string_view k, const char* v) : key(k), value(v == nullptr ? "" : v) {}
  Field(std::string_view k, const std::string& v) : key(k), value(v) {}
  template <std::integral T>
  requires(!std::same_as<T, bool> && !std::same_as<T, char>) Field(std::string_view k, T v)
      : key(k), value(std::to_string(v)) {}
  Field(std::string_view k, bool v) : key(k), value(v ? "true" : "false") {}
  Field(std::string_view k, double v);

  std::string_view key;
  std::string value;
};

/// `value` as it appears after `key=`: bare when it is plain, else quoted and escaped.
[[nodiscard]] std::string escape(std::string_view value);
/// The line without its time stamp and newline: "level=... event=... k=v ...".
[[nodiscard]] std::string format(Level level, std::string_view event,
                                 std::span<const Field> fields);
[[nodiscard]] inline std::string format(Level level, std::string_view event,
                                        std::initializer_list<Field> fields) {
  return format(level, event, std::span<const Field>(fields.begin(), fields.size()));
}
/// Writes "ts=... " + format(...) + "\n" to stderr in one write (lines of concurrent threads
/// never interleave).
void write(Level level, std::string_view event, std::span<const Field> fields);
inline void write(Level level, std::string_view event, std::initializer_list<Field> fields = {}) {
  write(level, event, std::span<const Field>(fields.begin(), fields.size()));
}

inline void info(std::string_view event, std::initializer_list<Field> fields = {}) {
  write(Level::info, event, fields);
}
inline void warn(std::string_view event, std::initializer_list<Field> fields = {}) {
  write(Level::warn, event, fields);
}
inline void error(std::string_view event, std::initializer_list<Field> fields = {}) {
  write(Level::error, event, fields);
}

}  // namespace ankle::daemon::log
