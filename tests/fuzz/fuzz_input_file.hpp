// Helper for fuzz targets whose parser reads a file: the input goes into one
// per-process temporary file, rewritten each iteration, removed at exit.
#pragma once

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

namespace terraloc::fuzz {

class InputFile {
 public:
  /// `name` ends the file name (its extension matters to some parsers).
  explicit InputFile(const std::string& name)
      : path_(std::filesystem::temp_directory_path().string() + "/terraloc-fuzz-" +
              std::to_string(::getpid()) + "-" + name) {}
  ~InputFile() { std::remove(path_.c_str()); }
  InputFile(const InputFile&) = delete;
  InputFile& operator=(const InputFile&) = delete;

  /// Replaces the file's content with `size` bytes; returns its path.
  const std::string& write(const std::uint8_t* data, std::size_t size) {
    std::FILE* f = std::fopen(path_.c_str(), "wb");
    if (f == nullptr) std::abort();  // the harness is broken, not the parser
    if (size > 0 && std::fwrite(data, 1, size, f) != size) std::abort();
    std::fclose(f);
    return path_;
  }

 private:
  std::string path_;
};

}  // namespace terraloc::fuzz
