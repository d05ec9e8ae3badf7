// Errors are values with a message a user can act on: what was wrong and where.
#pragma once

#include <stdexcept>

namespace dispatcher {

// A user-facing error: the message says what was wrong and where (file:line, key, value).
class Error : public std::runtime_error {
public:
  using std::runtime_error::runtime_error;
};

// An error that retrying cannot cure (a parse error in the scene): the job stops at once.
class FatalError : public Error {
public:
  using Error::Error;
};

// A render stopped because the master no longer wants it (Engine::cancel): nothing to report.
class Cancelled : public Error {
public:
  using Error::Error;
};

}  // namespace dispatcher
