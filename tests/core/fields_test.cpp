// SPDX-License-Identifier: MIT
// Field lists (core/fields.hpp): one visit() gives the keys to every visitor, and its rules
// to is_valid as a structured refusal.
#include "packetgrid/core/fields.hpp"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace packetgrid::core {
namespace {

enum class Colour { kRed, kBlue };
constexpr std::pair<Colour, const char*> kColourNames[] = {{Colour::kRed, "red"},
                                                           {Colour::kBlue, "blue"}};

struct Demo {
    double rate_per_s = 1.0;
    int count = 3;
    Colour colour = Colour::kBlue;
    template <class V>
    void visit(V& v) {
        v("rate_per_s", rate_per_s, {"1/s", "a rate"});
        v("count", count, {"", "a count"});
        v("colour", colour, {"", "a colour"}, EnumNames<Colour>(kColourNames));
        PG_RULE(v, rate_per_s, rate_per_s > 0.0);
        PG_RULE(v, count, count >= 1 && count <= 9);
    }
    bool is_valid(Refusal* why = nullptr) const { return check_rules(*this, why); }
};

// Collects what a visit shows: keys, units, rule texts.
struct Collect {
    std::vector<std::string> keys, units, rules;
    template <class T>
    void operator()(const char* key, T&, const FieldInfo& info) {
        keys.push_back(key);
        units.push_back(info.unit);
    }
    template <class E>
    void operator()(const char* key, E&, const FieldInfo& info, EnumNames<E>) {
        keys.push_back(key);
        units.push_back(info.unit);
    }
    template <class T>
    void rule(const char*, const T&, bool, const char* text) {
        rules.push_back(text);
    }
};

TEST(Fields, OneListGivesKeysUnitsAndRules) {
    Collect c;
    visit_const(Demo{}, c);
    EXPECT_EQ(c.keys, (std::vector<std::string>{"rate_per_s", "count", "colour"}));
    EXPECT_EQ(c.units, (std::vector<std::string>{"1/s", "", ""}));
    EXPECT_EQ(c.rules, (std::vector<std::string>{"rate_per_s > 0.0", "count >= 1 && count <= 9"}));
}

TEST(Fields, TheFirstBrokenRuleIsAStructuredRefusal) {
    Demo d;
    EXPECT_TRUE(d.is_valid());
    d.count = 12;
    d.rate_per_s = -1.0;
    Refusal why;
    EXPECT_FALSE(d.is_valid(&why));
    EXPECT_EQ(why.key, "rate_per_s");
    EXPECT_EQ(why.value, "-1");
    EXPECT_EQ(why.rule, "rate_per_s > 0.0");
    EXPECT_EQ(why.message(), "rate_per_s = -1 violates rate_per_s > 0.0");
    why.file = "a.toml";
    why.line = 3;
    why.column = 7;
    why.path = "vpp[0]";
    EXPECT_EQ(why.message(), "a.toml:3:7: vpp[0].rate_per_s = -1 violates rate_per_s > 0.0");
}

TEST(Fields, EnumsAreReadAndWrittenByName) {
    const EnumNames<Colour> names(kColourNames);
    Colour c = Colour::kRed;
    EXPECT_TRUE(parse_enum(names, "blue", &c));
    EXPECT_EQ(c, Colour::kBlue);
    EXPECT_FALSE(parse_enum(names, "green", &c));
    EXPECT_STREQ(enum_name(names, Colour::kRed), "red");
    EXPECT_EQ(enum_choices(names), "red or blue");
}

TEST(Fields, RequireValidThrowsTheRefusalUnderAHeading) {
    Demo d;
    d.count = 0;
    try {
        require_valid(d, "demo");
        FAIL();
    } catch (const ConfigError& e) {
        EXPECT_EQ(std::string(e.what()), "demo: count = 0 violates count >= 1 && count <= 9");
        ASSERT_TRUE(e.refusal().has_value());
        EXPECT_EQ(e.refusal()->key, "count");
    }
}

}  // namespace
}  // namespace packetgrid::core
