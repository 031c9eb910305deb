// Bounded reading of the text files terraloc takes from people (CSV logs,
// surveys, JSON catalogs): only regular files, a size, line and field limit,
// a leading UTF-8 byte-order mark dropped, and offending values quoted short.
#pragma once

#include <cstddef>
#include <cstdint>
#include <fstream>
#include <istream>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.hpp"

namespace terraloc::io {

/// Limits of one text input. The defaults fit every format in
/// docs/FORMATS.md with a wide margin: a CSV row of numbers is < 200 bytes, a
/// number < 40 characters, a column name < 100.
struct TextLimits {
  std::size_t max_line_bytes = std::size_t{1} << 20;  ///< 1 MiB per line
  std::size_t max_field_bytes = 4096;                  ///< one CSV field
  std::uintmax_t max_total_bytes = std::uintmax_t{1} << 30;  ///< 1 GiB per file
};

/// Bound of a time column in seconds: GPS and Unix seconds fit (1e10 s is
/// the year 2286), and differences keep µs resolution in a double.
inline constexpr double kMaxAbsTimeS = 1e10;

inline constexpr std::uintmax_t kMiB = std::uintmax_t{1} << 20;
inline constexpr std::uintmax_t kGiB = std::uintmax_t{1} << 30;

/// `value` for an error message: at most `max_chars` bytes (cut on a UTF-8
/// character boundary), control bytes shown as '?', in single quotes; a longer
/// value ends in "…" and says its length: 'abc…' (52428800 bytes).
std::string quote_value(std::string_view value, std::size_t max_chars = 80);
/// As quote_value() without the quotes and the length: for lists such as a
/// header's column names.
std::string shorten(std::string_view value, std::size_t max_chars = 200);

/// Checks that `path` is a regular file (not a directory, FIFO, socket or
/// device such as /dev/zero; a symlink is followed) of at most `max_bytes`.
/// The error starts with the path: "/dev/zero: not a regular file (a
/// character device)". Returns the file size.
Result<std::uintmax_t> check_regular_file(const std::string& path, std::uintmax_t max_bytes);

/// check_regular_file(), then opens the file in binary mode.
Result<std::ifstream> open_regular_file(const std::string& path, std::uintmax_t max_bytes);

/// Reads lines from a stream within TextLimits: no line longer than
/// max_line_bytes is ever held, and reading stops with an error past
/// max_total_bytes. A trailing '\r' is dropped, and a UTF-8 BOM at the start
/// of the first line. Errors name the 1-based line and the limit.
class LineReader {
 public:
  explicit LineReader(std::istream& in, TextLimits limits = {});

  /// The next line (valid until the next call). False at the end of the input
  /// or on an error; then failed() tells which.
  bool next(std::string_view* line);
  /// 1-based number of the line last returned.
  std::size_t line_number() const { return line_no_; }
  bool failed() const { return !error_.empty(); }
  /// "line 7: longer than the 1048576-byte line limit", or "" .
  const std::string& error() const { return error_; }

  /// Splits `line` at commas into `fields` (views into `line`, not trimmed).
  /// False, with error() naming the line, the field and the limit, when a
  /// field is longer than max_field_bytes.
  bool split(std::string_view line, std::vector<std::string_view>* fields);

  const TextLimits& limits() const { return limits_; }

 private:
  bool fill();

  std::istream& in_;
  TextLimits limits_;
  std::string buf_;
  std::size_t pos_ = 0, end_ = 0;
  std::string line_;
  std::size_t line_no_ = 0;
  std::uintmax_t total_ = 0;
  bool eof_ = false;
  std::string error_;
};

}  // namespace terraloc::io
