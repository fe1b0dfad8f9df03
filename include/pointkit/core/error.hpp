// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// pointkit's exception hierarchy. The library never prints and never exits: it throws one of these
/// with a one-line message that names the input (a file, a parameter and its value) and the
/// problem.

#include <stdexcept>
#include <string>

namespace pointkit {

/// Base of every error pointkit throws.
class Error : public std::runtime_error {
  public:
    explicit Error(const std::string& message) : std::runtime_error(message) {}
};

/// A file could not be opened, read, written or renamed.
class IoError : public Error {
  public:
    using Error::Error;
};

/// A file was readable but its contents are malformed (bad header, truncated data, lying counts).
class ParseError : public Error {
  public:
    using Error::Error;
};

/// A parameter or input violates a documented precondition (message names the parameter and value).
class InvalidArgument : public Error {
  public:
    using Error::Error;
};

/// A long-running operation was cancelled through its progress callback.
class Cancelled : public Error {
  public:
    using Error::Error;
};

}  // namespace pointkit
