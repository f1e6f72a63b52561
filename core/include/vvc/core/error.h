// Error types shared by every library.
//
// Two kinds of failure (STYLE.md, principle 3):
//  - bad user input and broken preconditions throw InputError (or IoError),
//    whose message names the file, line, key or value that is wrong;
//  - expected numerical outcomes (power flow diverged, OPF infeasible) are
//    returned as a status by the solver that met them, never thrown.
#pragma once

#include <stdexcept>
#include <string>

namespace vvc::core {

// Invalid input from a user: a file, a configuration value, a command-line flag.
class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& message) : std::runtime_error(message) {}
};

// A file could not be read or written (missing, unwritable, disk full).
class IoError : public std::runtime_error {
 public:
  explicit IoError(const std::string& message) : std::runtime_error(message) {}
};

// Builds "<source>:<line>: <what>" (line omitted when 0).
std::string Located(const std::string& source, int line, const std::string& what);

}  // namespace vvc::core
