// SPDX-License-Identifier: MIT
#include "packetgrid/net/detail/ui_logins.hpp"

#include <fmt/format.h>

#include <algorithm>

namespace packetgrid::net::detail {

UiLogins::UiLogins(Options options, std::function<double()> clock)
    : options_(options), clock_(std::move(clock)) {}

void UiLogins::evict_expired(double now_s) {
    std::erase_if(sessions_, [&](const auto& kv) {
        return now_s - kv.second.used_s > options_.idle_timeout_s ||
               now_s - kv.second.opened_s > options_.max_age_s;
    });
}

void UiLogins::evict_one_of(const std::string& token) {
    std::string whose = token;
    if (whose.empty()) {
        std::unordered_map<std::string_view, std::size_t> held;
        std::size_t most = 0;
        for (const auto& [id, e] : sessions_)
            if (const std::size_t n = ++held[e.token]; n > most) {
                most = n;
                whose = e.token;
            }
    }
    auto oldest = sessions_.end();
    for (auto it = sessions_.begin(); it != sessions_.end(); ++it)
        if (it->second.token == whose &&
            (oldest == sessions_.end() || it->second.used_s < oldest->second.used_s))
            oldest = it;
    if (oldest != sessions_.end()) sessions_.erase(oldest);
}

// A global least-recently-used eviction once let 1,100 sign-ins of a viewer end the
// operator's session: a principal's sign-ins end its own sessions first.
std::string UiLogins::open(Role role, std::string token) {
    const double now = clock_();
    evict_expired(now);
    const auto own = static_cast<std::size_t>(
        std::count_if(sessions_.begin(), sessions_.end(),
                      [&](const auto& kv) { return kv.second.token == token; }));
    if (own >= options_.max_sessions_per_principal && own > 0)
        evict_one_of(token);
    else if (sessions_.size() >= options_.max_sessions && !sessions_.empty())
        evict_one_of("");
    std::string id = random_token();
    sessions_[id] = {role, std::move(token), now, now};
    return id;
}

std::optional<Role> UiLogins::use(
    std::string_view id,
    const std::function<std::optional<Role>(const std::string&)>& role_of_token) {
    const double now = clock_();
    const auto it = sessions_.find(std::string(id));
    if (it == sessions_.end()) return std::nullopt;
    Entry& e = it->second;
    if (now - e.used_s > options_.idle_timeout_s || now - e.opened_s > options_.max_age_s ||
        role_of_token(e.token) != e.role) {
        sessions_.erase(it);
        return std::nullopt;
    }
    e.used_s = now;
    return e.role;
}

void UiLogins::close(std::string_view id) {
    sessions_.erase(std::string(id));
}

std::string_view cookie_value(std::string_view header, std::string_view name) {
    while (!header.empty()) {
        const auto end = header.find(';');
        std::string_view pair = header.substr(0, end);
        header = end == std::string_view::npos ? std::string_view() : header.substr(end + 1);
        while (!pair.empty() && pair.front() == ' ') pair.remove_prefix(1);
        const auto eq = pair.find('=');
        if (eq != std::string_view::npos && pair.substr(0, eq) == name) return pair.substr(eq + 1);
    }
    return {};
}

std::string session_cookie(std::string_view id, bool secure) {
    return fmt::format("{}={}; Path=/; HttpOnly; SameSite=Strict{}", kSessionCookie, id,
                       secure ? "; Secure" : "");
}

std::string expired_session_cookie(bool secure) {
    return fmt::format("{}=; Path=/; HttpOnly; SameSite=Strict; Max-Age=0{}", kSessionCookie,
                       secure ? "; Secure" : "");
}

}  // namespace packetgrid::net::detail
