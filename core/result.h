// Expected-style results for the meshing core: a value or an error code with a message.
// The core never throws across its API, never exits and never prints; callers map
// ErrorCode to their own error channel (the CLI to exit codes, the server to gRPC statuses).
#pragma once

#include <optional>
#include <string>
#include <utility>
#include <variant>

namespace hexmesh {

enum class ErrorCode {
  kInvalidArgument,    // the request is malformed: the message names the field and value
  kResourceExhausted,  // a budget (elements, depth, memory) would be exceeded
  kCancelled,          // the run context's cancel flag was raised
  kInternal,           // a broken invariant: a bug in hexmesh
};

const char* ToString(ErrorCode code);

struct Error {
  ErrorCode code = ErrorCode::kInternal;
  std::string message;
};

inline Error InvalidArgument(std::string msg) { return {ErrorCode::kInvalidArgument, std::move(msg)}; }
inline Error ResourceExhausted(std::string msg) { return {ErrorCode::kResourceExhausted, std::move(msg)}; }
inline Error Cancelled(std::string msg) { return {ErrorCode::kCancelled, std::move(msg)}; }
inline Error Internal(std::string msg) { return {ErrorCode::kInternal, std::move(msg)}; }

// Result<T>: holds either a T or an Error. Result<void> holds only an optional Error.
template <class T>
class Result {
 public:
  Result(T value) : v_(std::move(value)) {}           // NOLINT: implicit by design
  Result(Error error) : v_(std::move(error)) {}       // NOLINT: implicit by design
  bool ok() const { return v_.index() == 0; }
  explicit operator bool() const { return ok(); }
  T& value() & { return std::get<0>(v_); }
  const T& value() const& { return std::get<0>(v_); }
  T&& value() && { return std::get<0>(std::move(v_)); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }
  const Error& error() const { return std::get<1>(v_); }

 private:
  std::variant<T, Error> v_;
};

template <>
class Result<void> {
 public:
  Result() = default;
  Result(Error error) : e_(std::move(error)) {}  // NOLINT: implicit by design
  bool ok() const { return !e_.has_value(); }
  explicit operator bool() const { return ok(); }
  const Error& error() const { return *e_; }

 private:
  std::optional<Error> e_;
};

using Status = Result<void>;

}  // namespace hexmesh
