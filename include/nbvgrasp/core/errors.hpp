#pragma once

#include <stdexcept>
#include <string>

namespace nbvgrasp {

/// Base class of every error nbvgrasp throws at an API boundary. The message is meant for a person:
/// it names the file, field or value that is wrong and what was expected.
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

/// Bad user input: a malformed or missing file, a field of the wrong type, a NaN where a number is
/// needed.
class InputError : public Error {
 public:
  using Error::Error;
};

/// A configuration value that is unknown, of the wrong type or out of range.
class ConfigError : public InputError {
 public:
  using InputError::InputError;
};

/// A request that is well-formed but cannot be satisfied (an unreachable pose, an empty mask).
class InfeasibleError : public Error {
 public:
  using Error::Error;
};

/// The physics engine produced a non-finite or exploding state.
class PhysicsError : public Error {
 public:
  using Error::Error;
};

/// Lookup of a named component (backend, policy, detector, object id) that is not registered.
class NotFoundError : public Error {
 public:
  using Error::Error;
};

}  // namespace nbvgrasp
