// SPDX-License-Identifier: MIT
#pragma once

#include <stdexcept>
#include <string>

namespace packetgrid::core {

/// Root of packetgrid's exceptions. Configuration and I/O problems throw; hot paths (device
/// step, coordinator decision, QP solve) return status values instead.
class Error : public std::runtime_error {
  public:
    explicit Error(const std::string& what) : std::runtime_error(what) {}
};

/// A scenario, option or case that is malformed or violates a rule. The message names the
/// source (file:line:col where known), the key and the rule.
class ConfigError : public Error {
  public:
    explicit ConfigError(const std::string& what) : Error(what) {}
};

/// A file that cannot be read or written.
class IoError : public Error {
  public:
    explicit IoError(const std::string& what) : Error(what) {}
};

/// A numerical procedure that cannot continue (used outside hot paths only).
class SolverError : public Error {
  public:
    explicit SolverError(const std::string& what) : Error(what) {}
};

}  // namespace packetgrid::core
