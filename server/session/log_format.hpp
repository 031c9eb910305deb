// The spdlog formatter of terraloc-server: every record stays one line. The
// backstop behind printable() at each call that logs outside text: a message
// still holding a control character is escaped whole before formatting.
#pragma once

#include <spdlog/formatter.h>
#include <spdlog/pattern_formatter.h>

#include <memory>
#include <string>

#include "session/log_text.hpp"

namespace terraloc::service {

class OneLineFormatter final : public spdlog::formatter {
 public:
  explicit OneLineFormatter(std::unique_ptr<spdlog::formatter> inner = std::make_unique<spdlog::pattern_formatter>())
      : inner_(std::move(inner)) {}

  void format(const spdlog::details::log_msg& msg, spdlog::memory_buf_t& dest) override {
    const std::string_view text(msg.payload.data(), msg.payload.size());
    if (!has_control_char(text)) return inner_->format(msg, dest);
    const std::string escaped = printable(text);
    spdlog::details::log_msg one_line = msg;
    one_line.payload = escaped;
    inner_->format(one_line, dest);
  }
  std::unique_ptr<spdlog::formatter> clone() const override {
    return std::make_unique<OneLineFormatter>(inner_->clone());
  }

 private:
  std::unique_ptr<spdlog::formatter> inner_;
};

}  // namespace terraloc::service
