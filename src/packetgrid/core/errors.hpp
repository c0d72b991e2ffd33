// SPDX-License-Identifier: MIT
#pragma once

#include <optional>
#include <stdexcept>
#include <string>
#include <utility>

namespace packetgrid::core {

/// Why a value was refused, as data: the key, the value, the rule it breaks and, where the
/// value came from a file, its position. A scenario reader locates a refusal by its key; it
/// never parses a message back.
struct Refusal {
    std::string key;    ///< the field's key ("power_kw")
    std::string value;  ///< the refused value as text ("-1", "'x'")
    std::string rule;   ///< the rule it breaks ("power_kw > 0.0")
    std::string path;   ///< the table it sits in ("vpp[0].devices[1]"); may be empty
    std::string file;   ///< the file (or "--set ..."); may be empty
    int line = 0;       ///< 1-based; 0 when unknown
    int column = 0;

    static Refusal of(std::string key, std::string value, std::string rule) {
        Refusal r;
        r.key = std::move(key);
        r.value = std::move(value);
        r.rule = std::move(rule);
        return r;
    }
    /// "file:line:col: path.key = value violates rule", the parts that are known.
    std::string message() const;
};

inline std::string Refusal::message() const {
    std::string m;
    if (!file.empty()) {
        m.append(file);
        if (line > 0)
            m.append(":").append(std::to_string(line)).append(":").append(std::to_string(column));
        m.append(": ");
    }
    if (!path.empty()) m.append(path).append(".");
    m.append(key).append(" = ").append(value).append(" violates ").append(rule);
    return m;
}

/// Root of packetgrid's exceptions. Configuration and I/O problems throw; hot paths (device
/// step, coordinator decision, QP solve) return status values instead.
class Error : public std::runtime_error {
  public:
    explicit Error(const std::string& what) : std::runtime_error(what) {}
};

/// A scenario, option or case that is malformed or violates a rule. The message names the
/// source (file:line:col where known), the key and the rule; a rule's refusal is also kept
/// as data (refusal()).
class ConfigError : public Error {
  public:
    explicit ConfigError(const std::string& what) : Error(what) {}
    explicit ConfigError(Refusal refusal)
        : Error(refusal.message()), refusal_(std::move(refusal)) {}
    /// A refusal under a heading of its own ("fleet: power_kw = -1 violates ...").
    ConfigError(const std::string& heading, Refusal refusal)
        : Error(heading + ": " + refusal.message()), refusal_(std::move(refusal)) {}
    /// A refusal worded on its own (a wrong type, an unknown key): `what` is the message, the
    /// refusal the same facts as data.
    static ConfigError worded(const std::string& what, Refusal refusal) {
        ConfigError e(what);
        e.refusal_ = std::move(refusal);
        return e;
    }
    /// The refused value, when the error is a rule's refusal (or worded with one).
    const std::optional<Refusal>& refusal() const { return refusal_; }

  private:
    std::optional<Refusal> refusal_;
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

/// A run stopped on request (SIGINT, SIGTERM) before it finished; nothing was written.
class Interrupted : public Error {
  public:
    explicit Interrupted(const std::string& what) : Error(what) {}
};

}  // namespace packetgrid::core
