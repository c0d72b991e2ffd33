// SPDX-License-Identifier: MIT
#pragma once
// Internal to the net module: the routes of the server's HTTP API, as a function of the
// request and what the server offers them, with no socket in sight (the fuzz target and
// the tests call it directly). Never throws; never echoes input it has not validated.

#include <optional>
#include <string>
#include <string_view>

#include "packetgrid/net/credentials.hpp"
#include "packetgrid/net/detail/channel.hpp"
#include "packetgrid/net/detail/ui_logins.hpp"

namespace packetgrid::net::detail {

/// What became of an operator's reference.
enum class ReferenceOutcome {
    kApplied,    ///< the VPP follows it from its next period
    kNoSuchVpp,  ///< the server runs no VPP of that name
    kLockstep,   ///< in lockstep the grid side's reference decides each step
    kShard,      ///< the server is a shard: its aggregator takes references
};
/// Why a reference was not applied, for an error reply ("" for kApplied).
const char* why_not(ReferenceOutcome outcome);

/// What the routes need from the server.
class OperatorApi {
  public:
    virtual ~OperatorApi() = default;
    /// The role of the principal whose token this is (nullopt: none).
    virtual std::optional<Role> role_of(std::string_view token) = 0;
    virtual std::string state_json() = 0;
    /// GET /readyz: empty while the server is ready to serve (its state writable), otherwise
    /// why not. /healthz, liveness, stays true meanwhile.
    virtual std::string not_ready_because() { return {}; }
    virtual ReferenceOutcome set_reference(const std::string& vpp, double p_ref_mw) = 0;
    /// Checks an operator command; false with `why` to refuse it.
    virtual bool check_command(const std::string& command, std::string* why) = 0;
    /// Forwards a command to the grid processes; how many there were.
    virtual std::size_t forward_control(const std::string& command) = 0;
    /// The dashboard's file `name` (one of embedded_web_files(), web_assets.hpp), nullopt if
    /// it cannot be read.
    virtual std::optional<std::string> web_file(std::string_view name) = 0;
    /// The dashboard's sign-in sessions.
    virtual UiLogins& logins() = 0;
    /// Whether the server speaks TLS (a session cookie is then Secure, and the page's
    /// origin https).
    virtual bool serves_tls() const = 0;
};

/// The reply to one of the operator's routes, or nothing for a route that is not one (the
/// router then offers it to the next channel, and answers 404 if none takes it).
std::optional<HttpReply> handle_api(OperatorApi& api, const HttpRequestView& request);

/// Who makes a request: the role of its bearer token or, without one, of its session
/// cookie (renewing the session); `by_session` when it was the cookie.
struct Caller {
    std::optional<Role> role;
    bool by_session = false;
};
Caller caller_of(OperatorApi& api, const HttpRequestView& request);

/// Whether a browser's request comes from the server's own page: its Origin is this
/// server's (scheme and Host). A request that carries a session cookie must, so that another
/// site's page cannot act with the operator's cookie (SameSite=Strict is the first guard).
bool same_origin(const OperatorApi& api, const HttpRequestView& request);

/// The body of POST /api/reference: {"vpp": "pem", "p_ref_mw": 1.5}; false with `why`.
bool parse_reference_body(std::string_view body,
                          std::string* vpp,
                          double* p_ref_mw,
                          std::string* why);

/// `text` as a JSON string, bytes that are not UTF-8 replaced (never an exception).
std::string json_string(std::string_view text);

}  // namespace packetgrid::net::detail
