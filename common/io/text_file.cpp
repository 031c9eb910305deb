// Bounded line reading, regular-file checks and short quoting of bad values.
#include "io/text_file.hpp"

#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fmt/format.h>

namespace terraloc::io {
namespace {

constexpr std::size_t kChunk = 64 * 1024;
constexpr std::string_view kBom = "\xEF\xBB\xBF";

const char* file_kind(mode_t m) {
  if (S_ISDIR(m)) return "a directory";
  if (S_ISCHR(m)) return "a character device";
  if (S_ISBLK(m)) return "a block device";
  if (S_ISFIFO(m)) return "a FIFO (named pipe)";
  if (S_ISSOCK(m)) return "a socket";
  return "not a file";
}

}  // namespace

std::string shorten(std::string_view value, std::size_t max_chars) {
  std::size_t n = std::min(value.size(), max_chars);
  // Do not cut a UTF-8 sequence: back off over continuation bytes.
  if (n < value.size())
    while (n > 0 && (static_cast<unsigned char>(value[n]) & 0xC0) == 0x80) --n;
  std::string out;
  out.reserve(n + 4);
  for (std::size_t i = 0; i < n; ++i) {
    const auto c = static_cast<unsigned char>(value[i]);
    out += (c < 0x20 || c == 0x7F) ? '?' : static_cast<char>(c);
  }
  if (n < value.size()) out += "\xE2\x80\xA6";  // …
  return out;
}

std::string quote_value(std::string_view value, std::size_t max_chars) {
  std::string out = "'" + shorten(value, max_chars) + "'";
  if (value.size() > max_chars) out += fmt::format(" ({} bytes)", value.size());
  return out;
}

Result<std::uintmax_t> check_regular_file(const std::string& path, std::uintmax_t max_bytes) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return Error{fmt::format("{}: cannot open: {}", path, std::strerror(errno))};
  if (!S_ISREG(st.st_mode))
    return Error{fmt::format("{}: not a regular file ({}); give a file of the format", path, file_kind(st.st_mode))};
  const auto size = static_cast<std::uintmax_t>(st.st_size);
  if (size > max_bytes)
    return Error{fmt::format("{}: file of {} bytes exceeds the {}-byte size limit of this input", path, size,
                             max_bytes)};
  return size;
}

Result<std::ifstream> open_regular_file(const std::string& path, std::uintmax_t max_bytes) {
  auto ok = check_regular_file(path, max_bytes);
  if (!ok) return Error{ok.error()};
  std::ifstream in(path, std::ios::binary);
  if (!in) return Error{fmt::format("{}: cannot open: {}", path, std::strerror(errno))};
  return in;
}

LineReader::LineReader(std::istream& in, TextLimits limits) : in_(in), limits_(limits) {}

bool LineReader::fill() {
  if (eof_) return false;
  buf_.resize(kChunk);
  in_.read(buf_.data(), static_cast<std::streamsize>(buf_.size()));
  const auto got = static_cast<std::size_t>(in_.gcount());
  if (got < buf_.size()) eof_ = true;
  pos_ = 0;
  end_ = got;
  total_ += got;
  if (total_ > limits_.max_total_bytes) {
    error_ = fmt::format("line {}: input exceeds the {}-byte size limit", line_no_ + 1, limits_.max_total_bytes);
    return false;
  }
  return got > 0;
}

bool LineReader::next(std::string_view* line) {
  if (failed()) return false;
  line_.clear();
  bool any = false;
  while (true) {
    if (pos_ == end_ && !fill()) {
      if (failed() || !any) return false;
      break;  // last line without a newline
    }
    any = true;
    const char* b = buf_.data() + pos_;
    const auto* nl = static_cast<const char*>(std::memchr(b, '\n', end_ - pos_));
    const std::size_t take = nl != nullptr ? static_cast<std::size_t>(nl - b) : end_ - pos_;
    if (line_.size() + take > limits_.max_line_bytes) {
      error_ = fmt::format("line {}: longer than the {}-byte line limit", line_no_ + 1, limits_.max_line_bytes);
      return false;
    }
    line_.append(b, take);
    pos_ += take;
    if (nl != nullptr) {
      ++pos_;
      break;
    }
  }
  ++line_no_;
  std::string_view v(line_);
  if (line_no_ == 1 && v.substr(0, kBom.size()) == kBom) v.remove_prefix(kBom.size());
  if (!v.empty() && v.back() == '\r') v.remove_suffix(1);
  *line = v;
  return true;
}

bool LineReader::split(std::string_view line, std::vector<std::string_view>* fields) {
  fields->clear();
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    const std::string_view f =
        line.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start);
    if (f.size() > limits_.max_field_bytes) {
      error_ = fmt::format("line {}, field {}: {} is longer than the {}-byte field limit", line_no_,
                           fields->size() + 1, quote_value(f), limits_.max_field_bytes);
      return false;
    }
    fields->push_back(f);
    if (comma == std::string_view::npos) return true;
    start = comma + 1;
  }
}

}  // namespace terraloc::io
