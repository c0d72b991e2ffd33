// SPDX-License-Identifier: MIT
// The dashboard's sign-in sessions (net/detail/ui_logins.hpp) on a clock the test moves: how
// a session ends (idle, age, revocation, sign-out, eviction) and how its cookie is read.
#include "packetgrid/net/detail/ui_logins.hpp"

#include <gtest/gtest.h>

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
