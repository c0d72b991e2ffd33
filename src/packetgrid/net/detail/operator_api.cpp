// SPDX-License-Identifier: MIT
#include "packetgrid/net/detail/operator_api.hpp"

#include <fmt/format.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "packetgrid/net/detail/web_assets.hpp"
#include "packetgrid/net/grid_protocol.hpp"

namespace packetgrid::net::detail {

namespace {

HttpReply error(int status, std::string_view why) {
    return {status, fmt::format("{{\"error\":{}}}\n", json_string(why))};
}

std::string_view bearer(std::string_view authorization) {
    constexpr std::string_view kPrefix = "Bearer ";
    if (authorization.substr(0, kPrefix.size()) != kPrefix) return {};
    return authorization.substr(kPrefix.size());
}

// Fail closed: a route that controls the grid needs the operator role; reading the state a
// viewer's (an operator may read too).
std::optional<HttpReply> refuse_unless(OperatorApi& api, const HttpRequestView& r, Role needed) {
    const Caller c = caller_of(api, r);
    if (!c.role || *c.role == Role::kGrid)
        return error(401,
                     "a viewer or operator token (Authorization: Bearer) or a signed-in "
                     "session is required");
    if (c.by_session && r.method != "GET" && !same_origin(api, r))
        return error(403, "a signed-in request must come from this server's own page");
    if (needed == Role::kOperator && *c.role != Role::kOperator)
        return error(403, c.by_session ? "signed in as a viewer: you may watch but not control"
                                       : "this token may read the state but not control the VPP");
    return std::nullopt;
}

// The dashboard's sign-in: {"token": "..."} for a session cookie (docs/dashboard.md).
HttpReply post_session(OperatorApi& api, const HttpRequestView& r) {
    if (!r.origin.empty() && !same_origin(api, r))
        return error(403, "sign in from this server's own page");
    const auto j = nlohmann::json::parse(r.body, nullptr, false);
    const auto t = j.is_object() ? j.find("token") : j.end();
    if (t == j.end() || !t->is_string() || t->get_ref<const std::string&>().empty() ||
        t->get_ref<const std::string&>().size() > 256)
        return error(400, "the body must be {\"token\": \"...\"} with a token of 1-256 bytes");
    const std::string& token = t->get_ref<const std::string&>();
    const std::optional<Role> role = api.role_of(token);
    if (!role || *role == Role::kGrid) return error(401, "the server does not know this token");
    HttpReply reply{200, fmt::format("{{\"role\":\"{}\",\"idle_timeout_s\":{}}}\n",
                                     to_string(*role), api.logins().options().idle_timeout_s)};
    reply.set_cookie = session_cookie(api.logins().open(*role, token), api.serves_tls());
    return reply;
}

HttpReply session_route(OperatorApi& api, const HttpRequestView& r) {
    if (r.method == "POST") return post_session(api, r);
    if (r.method == "DELETE") {
        api.logins().close(cookie_value(r.cookie, kSessionCookie));
        HttpReply reply{200, "{\"ok\":true}\n"};
        reply.set_cookie = expired_session_cookie(api.serves_tls());
        return reply;
    }
    if (r.method != "GET") return error(405, "GET, POST or DELETE /api/session");
    const Caller c = caller_of(api, r);
    if (!c.by_session || !c.role) return error(401, "not signed in (or the session expired)");
    return {200, fmt::format("{{\"role\":\"{}\"}}\n", to_string(*c.role))};
}

HttpReply post_control(OperatorApi& api, const HttpRequestView& r) {
    // An operator's command for the grid process: checked here, applied there.
    const std::string body(r.body);
    if (nlohmann::json::parse(body, nullptr, false).is_discarded())
        return error(400, "the body must be JSON");
    std::string why;
    if (!api.check_command(body, &why)) return error(400, why);
    const std::size_t n = api.forward_control(body);
    if (n == 0) return error(409, "no grid process is connected");
    return {200, fmt::format("{{\"ok\":true,\"forwarded_to\":{}}}\n", n)};
}

HttpReply post_reference(OperatorApi& api, const HttpRequestView& r) {
    std::string vpp, why;
    double p_ref_mw = 0.0;
    if (!parse_reference_body(r.body, &vpp, &p_ref_mw, &why)) return error(400, why);
    const ReferenceOutcome outcome = api.set_reference(vpp, p_ref_mw);
    if (outcome == ReferenceOutcome::kApplied) return {200, "{\"ok\":true}\n"};
    return error(outcome == ReferenceOutcome::kNoSuchVpp ? 404 : 409, why_not(outcome));
}

}  // namespace

const char* why_not(ReferenceOutcome outcome) {
    switch (outcome) {
        case ReferenceOutcome::kApplied:
            return "";
        case ReferenceOutcome::kNoSuchVpp:
            return "no such VPP here";
        case ReferenceOutcome::kLockstep:
            return "this VPP runs in lockstep: the grid side's reference decides each step";
        case ReferenceOutcome::kShard:
            return "this server is a shard: references go to its aggregator";
    }
    return "?";
}

std::string json_string(std::string_view text) {
    return nlohmann::json(std::string(text))
        .dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

bool parse_reference_body(std::string_view body,
                          std::string* vpp,
                          double* p_ref_mw,
                          std::string* why) {
    const auto j = nlohmann::json::parse(body, nullptr, false);
    if (j.is_discarded() || !j.is_object()) {
        *why = "the body must be a JSON object";
        return false;
    }
    const auto p = j.find("p_ref_mw");
    if (p == j.end() || !p->is_number() || !std::isfinite(p->get<double>()) ||
        std::abs(p->get<double>()) > kMaxReferenceMw) {
        *why = "'p_ref_mw' must be a number in [-1e5, 1e5]";
        return false;
    }
    const auto v = j.find("vpp");
    if (v != j.end() && (!v->is_string() || v->get_ref<const std::string&>().size() > 64)) {
        *why = "'vpp' must be a string of at most 64 bytes";
        return false;
    }
    *vpp = v != j.end() ? v->get<std::string>() : std::string();
    *p_ref_mw = p->get<double>();
    return true;
}

Caller caller_of(OperatorApi& api, const HttpRequestView& r) {
    if (!r.authorization.empty()) return {api.role_of(bearer(r.authorization)), false};
    const std::string_view id = cookie_value(r.cookie, kSessionCookie);
    if (id.empty()) return {};
    return {api.logins().use(id, [&](const std::string& t) { return api.role_of(t); }), true};
}

bool same_origin(const OperatorApi& api, const HttpRequestView& r) {
    const std::string_view scheme = api.serves_tls() ? "https://" : "http://";
    return !r.host.empty() && r.origin.size() == scheme.size() + r.host.size() &&
           r.origin.substr(0, scheme.size()) == scheme && r.origin.substr(scheme.size()) == r.host;
}

std::optional<HttpReply> handle_api(OperatorApi& api, const HttpRequestView& r) {
    try {
        const bool get = r.method == "GET", post = r.method == "POST";
        if (get && r.target == "/healthz") return HttpReply{200, "{\"ok\":true}\n"};
        // Public like /healthz (a load balancer or supervisor probes it without a token): the
        // reason names a state, never a secret.
        if (get && r.target == "/readyz") {
            const std::string why = api.not_ready_because();
            if (why.empty()) return HttpReply{200, "{\"ready\":true}\n"};
            return HttpReply{503,
                             fmt::format("{{\"ready\":false,\"why\":{}}}\n", json_string(why))};
        }
        // The dashboard's page and assets: public (the page signs in to read anything).
        if (get)
            if (const auto name = web_file_name(r.target))
                if (auto file = api.web_file(*name))
                    return HttpReply{200, std::move(*file), web_content_type(*name)};
        if (r.target == "/api/session") return session_route(api, r);
        if (get && r.target == "/api/state") {
            if (auto refused = refuse_unless(api, r, Role::kViewer)) return *refused;
            return HttpReply{200, api.state_json()};
        }
        if (post && r.target == "/api/control") {
            if (auto refused = refuse_unless(api, r, Role::kOperator)) return *refused;
            return post_control(api, r);
        }
        if (post && r.target == "/api/reference") {
            if (auto refused = refuse_unless(api, r, Role::kOperator)) return *refused;
            return post_reference(api, r);
        }
        return std::nullopt;
    } catch (const std::exception&) {
        return error(500, "internal error");
    }
}

}  // namespace packetgrid::net::detail
