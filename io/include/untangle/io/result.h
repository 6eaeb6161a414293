// Error values for the io/ and cli/ boundary (STYLE.md "Errors"): bad files and arguments are
// answered with a message naming the file, the glTF object and the fault, never an exception.
#pragma once

#include <cassert>
#include <string>
#include <utility>
#include <variant>

namespace untangle::io {

struct Error {
  std::string message;  ///< one line: "FILE: OBJECT: fault"
};

/// A value or an Error (std::expected is C++23).
template <class T>
class [[nodiscard]] Result {
 public:
  Result(T value) : state_(std::move(value)) {}
  Result(Error error) : state_(std::move(error)) {}

  bool ok() const { return state_.index() == 0; }
  explicit operator bool() const { return ok(); }
  T& value() { assert(ok()); return std::get<0>(state_); }
  const T& value() const { assert(ok()); return std::get<0>(state_); }
  T& operator*() { return value(); }
  const T& operator*() const { return value(); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  const Error& error() const { assert(!ok()); return std::get<1>(state_); }

 private:
  std::variant<T, Error> state_;
};

struct Ok {};
using Status = Result<Ok>;

}  // namespace untangle::io
