// SPDX-License-Identifier: MIT
// The operator API's routes and bodies (docs/protocol.md, "Endpoints"): any method,
// target, token and body get a status and a JSON body, never an exception; the reference
// and command parsers take any bytes.
#include <cmath>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "fuzz_check.hpp"
#include "packetgrid/net/detail/operator_api.hpp"
#include "packetgrid/net/detail/web_assets.hpp"
#include "packetgrid/sim/operator_command.hpp"

using namespace packetgrid;

namespace {

// A server with one VPP, an operator "op" and a viewer "view"; commands are checked by the
// real command parser.
class FakeServer final : public net::detail::OperatorApi {
  public:
    std::optional<net::Role> role_of(std::string_view token) override {
        if (token == "op") return net::Role::kOperator;
        if (token == "view") return net::Role::kViewer;
        return std::nullopt;
    }
    std::string state_json() override { return "{\"vpp\":{}}\n"; }
    net::detail::ReferenceOutcome set_reference(const std::string& vpp, double) override {
        return vpp.empty() || vpp == "pem" ? net::detail::ReferenceOutcome::kApplied
                                           : net::detail::ReferenceOutcome::kNoSuchVpp;
    }
    bool check_command(const std::string& command, std::string* why) override {
        sim::OperatorCommand c;
        return sim::parse_operator_command(command, &c, why);
    }
    std::size_t forward_control(const std::string&) override { return 1; }
    std::optional<std::string> web_file(std::string_view name) override {
        return net::detail::web_file(name, {});
    }
    net::detail::UiLogins& logins() override { return logins_; }
    bool serves_tls() const override { return false; }

  private:
    net::detail::UiLogins logins_{net::detail::UiLogins::Options{}};
};

// The input as "method\ntarget\nauthorization\nbody" (missing parts empty).
std::string_view next_part(std::string_view* rest) {
    const auto nl = rest->find('\n');
    const std::string_view part = rest->substr(0, nl);
    *rest = nl == std::string_view::npos ? std::string_view() : rest->substr(nl + 1);
    return part;
}

// What any reply of the API must be, whatever the request.
void check_reply(const net::detail::HttpRequestView& r, const net::detail::HttpReply& reply) {
    // Only a sign-in sets a session, and never with the token in it.
    if (!reply.set_cookie.empty())
        PG_FUZZ_CHECK(
            r.target == "/api/session" && reply.set_cookie.find("HttpOnly") != std::string::npos,
            "a session cookie from the sign-in only, HttpOnly");
    PG_FUZZ_CHECK(reply.status >= 200 && reply.status < 600, "an HTTP status");
    // JSON, but for the dashboard's files, which only a GET of their own paths gets.
    if (reply.content_type == "application/json") {
        PG_FUZZ_CHECK(!nlohmann::json::parse(reply.body, nullptr, false).is_discarded(),
                      "the reply is JSON");
    } else {
        const auto name = net::detail::web_file_name(r.target);
        PG_FUZZ_CHECK(r.method == "GET" && name && reply.body == net::detail::web_file(*name, {}),
                      "a file only for its own path");
    }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    std::string_view rest(reinterpret_cast<const char*>(data), size);
    net::detail::HttpRequestView r;
    r.method = next_part(&rest);
    r.target = next_part(&rest);
    // The third line is the Authorization header, or "Cookie: ..." for the dashboard's
    // session (then the request carries the server's own Origin, as its page's would).
    const std::string_view third = next_part(&rest);
    constexpr std::string_view kCookie = "Cookie: ";
    if (third.substr(0, kCookie.size()) == kCookie) {
        r.cookie = third.substr(kCookie.size());
        r.origin = "http://127.0.0.1:8750";
        r.host = "127.0.0.1:8750";
    } else {
        r.authorization = third;
    }
    r.body = rest;
    FakeServer server;
    // A session to find: the fuzzer's cookie names it only by chance, or as the corpus does.
    server.logins().open(net::Role::kOperator, "op");
    const std::optional<net::detail::HttpReply> answered = net::detail::handle_api(server, r);
    // Nothing for a route not the API's (the router's 404 then says nothing of the request).
    if (answered) check_reply(r, *answered);
    std::string vpp, why;
    double p = 0.0;
    if (net::detail::parse_reference_body(r.body, &vpp, &p, &why))
        PG_FUZZ_CHECK(std::isfinite(p) && std::abs(p) <= 1e5, "a reference in range");
    sim::OperatorCommand c;
    (void)sim::parse_operator_command(r.body, &c, &why);
    return 0;
}
