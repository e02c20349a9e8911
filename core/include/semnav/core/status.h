// Expected failures are return values: Result<T> holds a value or an Error (code + message).
// Programming errors assert. Only the api layer maps ErrorCode to HTTP status codes.
#pragma once

#include <expected>
#include <string>
#include <utility>

namespace semnav {

enum class ErrorCode {
  kInvalidArgument,     // the caller's input is malformed or out of range
  kNotFound,            // a named thing does not exist
  kFailedPrecondition,  // the system is not in a state that allows the request
  kConflict,            // the request conflicts with the current state (e.g. a task runs)
  kUnavailable,         // a resource is temporarily unavailable
  kIo,                  // file or database I/O failed
  kCorrupt,             // stored data failed an integrity check
  kInternal,            // an unexpected failure inside the system
};

// Stable machine-readable name of a code, e.g. "invalid_argument".
const char* ErrorCodeName(ErrorCode code);

struct Error {
  ErrorCode code = ErrorCode::kInternal;
  std::string message;
};

template <typename T>
using Result = std::expected<T, Error>;
using Status = std::expected<void, Error>;

inline std::unexpected<Error> MakeError(ErrorCode code, std::string message) {
  return std::unexpected<Error>(Error{code, std::move(message)});
}

inline Status OkStatus() { return {}; }

}  // namespace semnav
