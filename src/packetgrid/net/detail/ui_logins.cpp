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

std::string UiLogins::open(Role role, std::string token) {
    const double now = clock_();
    evict_expired(now);
    if (sessions_.size() >= options_.max_sessions && !sessions_.empty()) {
        const auto oldest = std::min_element(
            sessions_.begin(), sessions_.end(),
            [](const auto& a, const auto& b) { return a.second.used_s < b.second.used_s; });
        sessions_.erase(oldest);
    }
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
