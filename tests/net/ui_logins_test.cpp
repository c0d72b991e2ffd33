// SPDX-License-Identifier: MIT
// The dashboard's sign-in sessions (net/detail/ui_logins.hpp) on a clock the test moves: how
// a session ends (idle, age, revocation, sign-out, eviction) and how its cookie is read.
#include "packetgrid/net/detail/ui_logins.hpp"

#include <gtest/gtest.h>

#include <vector>

namespace packetgrid::net::detail {
namespace {

struct Clocked {
    double now_s = 1000.0;
    std::optional<Role> holder_role = Role::kOperator;  // what the token is worth now
    UiLogins logins;
    explicit Clocked(UiLogins::Options o = {}) : logins(o, [this] { return now_s; }) {}
    std::optional<Role> use(const std::string& id) {
        return logins.use(id, [this](const std::string&) { return holder_role; });
    }
};

TEST(UiLogins, ASessionLastsWhileUsedAndEndsAfterItsIdleTimeout) {
    Clocked c;
    const std::string id = c.logins.open(Role::kOperator, "tok");
    EXPECT_EQ(id.size(), 32u);
    for (int i = 0; i < 10; ++i) {  // used every 10 minutes for 100 minutes: still alive
        c.now_s += 600.0;
        EXPECT_EQ(c.use(id), Role::kOperator) << i;
    }
    c.now_s += 901.0;  // idle past 15 minutes
    EXPECT_EQ(c.use(id), std::nullopt);
    EXPECT_EQ(c.logins.size(), 0u);
}

TEST(UiLogins, ASessionEndsAtItsMaximumAgeEvenWhenUsed) {
    UiLogins::Options o;
    o.max_age_s = 3600.0;
    Clocked c(o);
    c.holder_role = Role::kViewer;
    const std::string id = c.logins.open(Role::kViewer, "tok");
    for (int i = 0; i < 5; ++i) {
        c.now_s += 600.0;
        EXPECT_EQ(c.use(id), Role::kViewer);
    }
    c.now_s += 601.0;  // 3,601 s after sign-in
    EXPECT_EQ(c.use(id), std::nullopt);
}

TEST(UiLogins, ARevokedOrDemotedTokenEndsItsSessionsAtTheirNextUse) {
    Clocked c;
    const std::string id = c.logins.open(Role::kOperator, "tok");
    c.holder_role = Role::kViewer;  // the principal now holds less
    EXPECT_EQ(c.use(id), std::nullopt);
    const std::string again = c.logins.open(Role::kViewer, "tok");
    c.holder_role = std::nullopt;  // revoked
    EXPECT_EQ(c.use(again), std::nullopt);
}

TEST(UiLogins, SigningOutEndsOnlyThatSessionAndUnknownIdsAreNobody) {
    Clocked c;
    const std::string a = c.logins.open(Role::kOperator, "tok");
    const std::string b = c.logins.open(Role::kOperator, "tok");
    EXPECT_NE(a, b);
    c.logins.close(a);
    EXPECT_EQ(c.use(a), std::nullopt);
    EXPECT_EQ(c.use(b), Role::kOperator);
    EXPECT_EQ(c.use(""), std::nullopt);
    EXPECT_EQ(c.use(std::string(32, '0')), std::nullopt);
}

TEST(UiLogins, BeyondItsCapacityTheLeastRecentlyUsedSessionEnds) {
    UiLogins::Options o;
    o.max_sessions = 3;
    Clocked c(o);
    c.holder_role = Role::kViewer;
    std::vector<std::string> ids;
    for (int i = 0; i < 3; ++i) {
        ids.push_back(c.logins.open(Role::kViewer, "tok"));
        c.now_s += 1.0;
    }
    EXPECT_TRUE(c.use(ids[0]));  // ids[1] is now the least recently used
    c.now_s += 1.0;
    ids.push_back(c.logins.open(Role::kViewer, "tok"));
    EXPECT_EQ(c.logins.size(), 3u);
    EXPECT_FALSE(c.use(ids[1]));
    EXPECT_TRUE(c.use(ids[0]));
    EXPECT_TRUE(c.use(ids[3]));
}

// Probe 13: 1,100 sign-ins of a viewer in half a second once ended the operator's session
// (a least-recently-used eviction over all 1,024). A principal's sign-ins end its own.
TEST(UiLogins, AViewersSignInsEndOnlyItsOwnSessions) {
    Clocked c;
    const auto role_of = [](const std::string& token) {
        return token == "op-token" ? std::optional(Role::kOperator) : std::optional(Role::kViewer);
    };
    const std::string op = c.logins.open(Role::kOperator, "op-token");
    std::vector<std::string> viewer;
    for (int i = 0; i < 1100; ++i) {
        c.now_s += 0.5 / 1100;
        viewer.push_back(c.logins.open(Role::kViewer, "view-token"));
    }
    EXPECT_EQ(c.logins.use(op, role_of), Role::kOperator);
    const std::size_t cap = c.logins.options().max_sessions_per_principal;
    EXPECT_EQ(c.logins.size(), 1 + cap);
    EXPECT_EQ(c.logins.use(viewer.back(), role_of), Role::kViewer);
    EXPECT_EQ(c.logins.use(viewer[viewer.size() - cap], role_of), Role::kViewer);
    EXPECT_EQ(c.logins.use(viewer[viewer.size() - cap - 1], role_of), std::nullopt);
}

// Full with many principals' sessions, a sign-in ends one of the principal that holds most.
TEST(UiLogins, FullASignInEndsASessionOfThePrincipalHoldingMost) {
    UiLogins::Options o;
    o.max_sessions = 4;
    o.max_sessions_per_principal = 3;
    Clocked c(o);
    const auto anyone = [](const std::string&) { return std::optional(Role::kViewer); };
    const std::string a = c.logins.open(Role::kViewer, "a");
    c.now_s += 1.0;
    const std::string b1 = c.logins.open(Role::kViewer, "b");
    c.now_s += 1.0;
    const std::string b2 = c.logins.open(Role::kViewer, "b");
    c.now_s += 1.0;
    const std::string b3 = c.logins.open(Role::kViewer, "b");
    c.now_s += 1.0;
    const std::string d = c.logins.open(Role::kViewer, "d");
    EXPECT_EQ(c.logins.size(), 4u);
    EXPECT_TRUE(c.logins.use(a, anyone));  // a's is the oldest, but b holds most
    EXPECT_FALSE(c.logins.use(b1, anyone));
    EXPECT_TRUE(c.logins.use(b2, anyone));
    EXPECT_TRUE(c.logins.use(b3, anyone));
    EXPECT_TRUE(c.logins.use(d, anyone));
}

TEST(UiLogins, TheCookieIsFoundAmongOthersAndItsAttributesKeepItFromScripts) {
    EXPECT_EQ(cookie_value("pg_session=abc", kSessionCookie), "abc");
    EXPECT_EQ(cookie_value("theme=dark; pg_session=abc; x=1", kSessionCookie), "abc");
    EXPECT_EQ(cookie_value("xpg_session=abc", kSessionCookie), "");
    EXPECT_EQ(cookie_value("pg_session", kSessionCookie), "");
    EXPECT_EQ(cookie_value("", kSessionCookie), "");
    EXPECT_EQ(cookie_value(";;; =;pg_session=;", kSessionCookie), "");
    EXPECT_EQ(session_cookie("abc", false), "pg_session=abc; Path=/; HttpOnly; SameSite=Strict");
    EXPECT_EQ(session_cookie("abc", true),
              "pg_session=abc; Path=/; HttpOnly; SameSite=Strict; Secure");
    EXPECT_NE(expired_session_cookie(false).find("Max-Age=0"), std::string::npos);
}

}  // namespace
}  // namespace packetgrid::net::detail
