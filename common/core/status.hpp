// The one error convention: Result<T> (a value or a human-readable reason) and
// Status = Result<void> (success, or the reason an operation without a value failed).
#pragma once

#include <string>
#include <utility>
#include <variant>

namespace terraloc {

/// An error with a one-line message that names what was wrong.
struct Error {
  std::string message;
};

/// Minimal expected-like result: holds either a T or an Error.
template <typename T>
class Result {
 public:
  Result(T value) : v_(std::move(value)) {}          // NOLINT(google-explicit-constructor)
  Result(Error error) : v_(std::move(error)) {}      // NOLINT(google-explicit-constructor)

  bool ok() const { return std::holds_alternative<T>(v_); }
  explicit operator bool() const { return ok(); }
  const T& value() const& { return std::get<T>(v_); }
  T& value() & { return std::get<T>(v_); }
  T&& value() && { return std::get<T>(std::move(v_)); }
  const T& operator*() const& { return value(); }
  T& operator*() & { return value(); }
  const T* operator->() const { return &value(); }
  T* operator->() { return &value(); }
  const std::string& error() const { return std::get<Error>(v_).message; }

 private:
  std::variant<T, Error> v_;
};

/// Result of an operation that produces no value: success, or an Error.
/// `Status::Ok()` (or `{}`) is success; an `Error{...}` converts to a failure.
template <>
class Result<void> {
 public:
  Result() = default;
  Result(Error error) : error_(std::move(error.message)), failed_(true) {}  // NOLINT(google-explicit-constructor)
  static Result Ok() { return {}; }

  bool ok() const { return !failed_; }
  explicit operator bool() const { return ok(); }
  /// The failure's message; empty on success (so `<< s.error()` is safe in a test).
  const std::string& error() const { return error_; }

 private:
  std::string error_;
  bool failed_ = false;
};

using Status = Result<void>;

}  // namespace terraloc
