// The error type every module returns for expected failures (bad file,
// unplugged camera, timeout, no convergence). Programming errors abort instead.
#pragma once

#include <iosfwd>
#include <optional>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <variant>

// Programming errors (an API misused, an invariant broken) are checked and
// abort with the condition, the message and where; expected failures return
// a Status. `message` (a string) is evaluated only when the check fails.
#define MOCAP_CHECK(condition, message)                                                         \
  do {                                                                                          \
    if (!(condition)) ::mocap::check_internal::Fail(__FILE__, __LINE__, #condition, (message)); \
  } while (false)

namespace mocap {

enum class ErrorCode {
  kOk = 0,
  kInvalidArgument,     // a caller or command-line value is out of range
  kParseError,          // malformed file content; message starts "file:line:"
  kNotFound,            // file, camera, segment or key does not exist
  kIoError,             // read/write failed at the OS level
  kPermissionDenied,    // the OS refused access to a file or device
  kFailedPrecondition,  // call in the wrong state (message names the state)
  kUnavailable,         // device gone or busy
  kTimeout,
  kNotConverged,
  kUnsupported,  // valid input this build cannot handle
  kInternal,
};

std::string_view ErrorCodeName(ErrorCode code);

class [[nodiscard]] Status {
 public:
  Status() = default;  // OK
  Status(ErrorCode code, std::string message) : code_(code), message_(std::move(message)) {}

  static Status Ok() { return {}; }

  bool ok() const { return code_ == ErrorCode::kOk; }
  ErrorCode code() const { return code_; }
  const std::string& message() const { return message_; }
  // "ParseError: walk.bvh:12: expected ..." or "OK".
  std::string ToString() const;

  // Returns a copy with `context` prepended ("context: message").
  Status WithContext(std::string_view context) const;

 private:
  ErrorCode code_ = ErrorCode::kOk;
  std::string message_;
};

std::ostream& operator<<(std::ostream& os, const Status& status);

Status InvalidArgumentError(std::string message);
Status NotFoundError(std::string message);
Status IoError(std::string message);
Status PermissionDeniedError(std::string message);
// "<path>: <action>: <system reason>" with the code that fits `errno_value`
// (ENOENT: NotFound, EACCES/EPERM: PermissionDenied, else IoError).
Status ErrnoError(std::string_view path, std::string_view action, int errno_value);
Status FailedPreconditionError(std::string message);
Status UnsupportedError(std::string message);
Status InternalError(std::string message);
Status UnavailableError(std::string message);  // a device gone or busy
Status TimeoutError(std::string message);
Status NotConvergedError(std::string message);  // a solver that did not reach its tolerance
// A parse error located at file:line (line is 1-based; 0 means "whole file").
Status ParseError(std::string_view file, int line, std::string_view what);

namespace check_internal {
// Prints "file:line: check failed: condition: message" and aborts.
[[noreturn]] void Fail(const char* file, int line, const char* condition, std::string_view message);
}  // namespace check_internal

// Either a value or an error status. Accessing the value of an error aborts:
// that is a programming error, not an expected failure.
template <typename T>
class [[nodiscard]] Result {
 public:
  Result(T value) : data_(std::move(value)) {}        // NOLINT: implicit by design
  Result(Status status) : data_(std::move(status)) {  // NOLINT
    MOCAP_CHECK(!std::get<Status>(data_).ok(), "a Result made from an OK status has no value");
  }

  bool ok() const { return std::holds_alternative<T>(data_); }
  explicit operator bool() const { return ok(); }

  const Status& status() const {
    static const Status kOkStatus;
    return ok() ? kOkStatus : std::get<Status>(data_);
  }

  T& value() & {
    CheckOk();
    return std::get<T>(data_);
  }
  const T& value() const& {
    CheckOk();
    return std::get<T>(data_);
  }
  T&& value() && {
    CheckOk();
    return std::get<T>(std::move(data_));
  }

  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }
  T&& operator*() && { return std::move(*this).value(); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }

 private:
  void CheckOk() const {
    MOCAP_CHECK(ok(), "Result::value() on error: " + std::get<Status>(data_).ToString());
  }
  std::variant<T, Status> data_;
};

}  // namespace mocap

// Propagates an error Status from an expression returning Status.
#define MOCAP_RETURN_IF_ERROR(expr)                \
  do {                                             \
    ::mocap::Status mocap_status_ = (expr);        \
    if (!mocap_status_.ok()) return mocap_status_; \
  } while (false)

#define MOCAP_CONCAT_INNER_(a, b) a##b
#define MOCAP_CONCAT_(a, b) MOCAP_CONCAT_INNER_(a, b)
// `MOCAP_ASSIGN_OR_RETURN(auto x, Foo());` declares x from a Result or returns
// its error.
#define MOCAP_ASSIGN_OR_RETURN(lhs, expr) \
  MOCAP_ASSIGN_OR_RETURN_IMPL_(MOCAP_CONCAT_(mocap_result_, __LINE__), lhs, expr)
#define MOCAP_ASSIGN_OR_RETURN_IMPL_(tmp, lhs, expr) \
  auto tmp = (expr);                                 \
  if (!tmp.ok()) return tmp.status();                \
  lhs = std::move(tmp).value()
