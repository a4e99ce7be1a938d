#include "mocap/core/status.h"

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <iostream>

namespace mocap {

std::string_view ErrorCodeName(ErrorCode code) {
  switch (code) {
    case ErrorCode::kOk:
      return "OK";
    case ErrorCode::kInvalidArgument:
      return "InvalidArgument";
    case ErrorCode::kParseError:
      return "ParseError";
    case ErrorCode::kNotFound:
      return "NotFound";
    case ErrorCode::kIoError:
      return "IoError";
    case ErrorCode::kPermissionDenied:
      return "PermissionDenied";
    case ErrorCode::kFailedPrecondition:
      return "FailedPrecondition";
    case ErrorCode::kUnavailable:
      return "Unavailable";
    case ErrorCode::kTimeout:
      return "Timeout";
    case ErrorCode::kNotConverged:
      return "NotConverged";
    case ErrorCode::kUnsupported:
      return "Unsupported";
    case ErrorCode::kInternal:
      return "Internal";
  }
  return "Unknown";
}

std::string Status::ToString() const {
  if (ok()) return "OK";
  return std::string(ErrorCodeName(code_)) + ": " + message_;
}

Status Status::WithContext(std::string_view context) const {
  if (ok()) return *this;
  return Status(code_, std::string(context) + ": " + message_);
}

std::ostream& operator<<(std::ostream& os, const Status& status) { return os << status.ToString(); }

Status InvalidArgumentError(std::string message) {
  return {ErrorCode::kInvalidArgument, std::move(message)};
}
Status NotFoundError(std::string message) { return {ErrorCode::kNotFound, std::move(message)}; }
Status IoError(std::string message) { return {ErrorCode::kIoError, std::move(message)}; }
Status PermissionDeniedError(std::string message) {
  return {ErrorCode::kPermissionDenied, std::move(message)};
}
Status ErrnoError(std::string_view path, std::string_view action, int errno_value) {
  std::string message =
      std::string(path) + ": " + std::string(action) + ": " + std::strerror(errno_value);
  switch (errno_value) {
    case ENOENT:
    case ENOTDIR:
      return NotFoundError(std::move(message));
    case EACCES:
    case EPERM:
    case EROFS:
      return PermissionDeniedError(std::move(message));
    default:
      return IoError(std::move(message));
  }
}
Status FailedPreconditionError(std::string message) {
  return {ErrorCode::kFailedPrecondition, std::move(message)};
}
Status UnsupportedError(std::string message) {
  return {ErrorCode::kUnsupported, std::move(message)};
}
Status InternalError(std::string message) { return {ErrorCode::kInternal, std::move(message)}; }
Status UnavailableError(std::string message) {
  return {ErrorCode::kUnavailable, std::move(message)};
}
Status TimeoutError(std::string message) { return {ErrorCode::kTimeout, std::move(message)}; }
Status NotConvergedError(std::string message) {
  return {ErrorCode::kNotConverged, std::move(message)};
}

namespace check_internal {

void Fail(const char* file, int line, const char* condition, std::string_view message) {
  std::cerr << file << ":" << line << ": check failed: " << condition;
  if (!message.empty()) std::cerr << ": " << message;
  std::cerr << std::endl;
  std::abort();
}

}  // namespace check_internal
Status ParseError(std::string_view file, int line, std::string_view what) {
  std::string message(file);
  if (line > 0) message += ":" + std::to_string(line);
  message += ": ";
  message += what;
  return {ErrorCode::kParseError, std::move(message)};
}

}  // namespace mocap
