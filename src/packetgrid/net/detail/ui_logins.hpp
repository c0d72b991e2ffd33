// SPDX-License-Identifier: MIT
#pragma once
// Internal to the net module: the dashboard's sign-ins (docs/dashboard.md, "Signing in").
//
// The page sends a viewer's or operator's token once, to POST /api/session; the server
// answers with a session id in an HttpOnly, SameSite=Strict cookie, so the token never stays
// in the page, its storage or a URL, and no script can read the session. A session ends
// after `idle_timeout_s` without a request or a live stream open, at `max_age_s` in any
// case, when its holder signs out, or when the token's principal is revoked (each use checks
// the role again through `still_valid`).

#include <chrono>
#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>

#include "packetgrid/net/credentials.hpp"

namespace packetgrid::net::detail {

/// The cookie that carries a session id.
inline constexpr std::string_view kSessionCookie = "pg_session";

class UiLogins {
  public:
    struct Options {
        /// A session unused this long ends (a live stream counts as use while it is open).
        double idle_timeout_s = 900.0;
        /// A session ends this long after sign-in, used or not: a stolen cookie is of use
        /// for a working day at most.
        double max_age_s = 12 * 3600.0;
        /// Sessions at most; signing in beyond it ends the one least recently used of the
        /// principal that holds the most (only a holder of a token can sign in, so this
        /// bounds memory, not access).
        std::size_t max_sessions = 1024;
        /// Sessions of one principal (one token) at most; its sign-in beyond it ends its own
        /// least recently used, so a viewer signing in over and over ends none of the
        /// operator's.
        std::size_t max_sessions_per_principal = 16;
    };
    /// `clock`: seconds on a monotonic clock (a test passes its own).
    explicit UiLogins(Options options, std::function<double()> clock = steady_seconds);

    /// A new session for a principal of `role` who proved it with `token`; returns its id
    /// (128 random bits, hexadecimal).
    std::string open(Role role, std::string token);
    /// The role of session `id`, renewing its idle time; nullopt if there is no such
    /// session, it has expired, or its token no longer has that role (`role_of_token`).
    std::optional<Role> use(
        std::string_view id,
        const std::function<std::optional<Role>(const std::string&)>& role_of_token);
    void close(std::string_view id);
    std::size_t size() const { return sessions_.size(); }
    const Options& options() const { return options_; }

    static double steady_seconds() {
        return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
            .count();
    }

  private:
    struct Entry {
        Role role = Role::kViewer;
        std::string token;  // to check it still holds the role (revocation)
        double opened_s = 0.0, used_s = 0.0;
    };
    void evict_expired(double now_s);
    /// Ends the least recently used session of `token`'s principal, or of the principal
    /// with the most sessions when `token` is empty.
    void evict_one_of(const std::string& token);

    Options options_;
    std::function<double()> clock_;
    std::unordered_map<std::string, Entry> sessions_;
};

/// The value of cookie `name` in a Cookie header ("a=1; pg_session=abc"), "" if absent.
std::string_view cookie_value(std::string_view cookie_header, std::string_view name);

/// The Set-Cookie header of a new session (Secure over TLS).
std::string session_cookie(std::string_view id, bool secure);
/// The Set-Cookie header that ends it in the browser.
std::string expired_session_cookie(bool secure);

}  // namespace packetgrid::net::detail
