// SPDX-License-Identifier: MIT
// The PSS/E readers: RAW cases read into the MATPOWER model (checked against the solved
// voltages PSS/E stored in each file) and DYR records bound to their machines, and the
// errors both give for what they cannot read.

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/grid/power_flow.hpp"
#include "packetgrid/grid/psse_raw_reader.hpp"
#include "packetgrid/phasor/dynamic_models.hpp"
#include "test_support.hpp"

namespace pg = packetgrid;
using pg::grid::parse_psse_raw;

namespace {

std::string error_of(const std::function<void()>& f) {
    try {
        f();
    } catch (const pg::core::Error& e) {
        return e.what();
    }
    return "";
}

// A two-bus v33 case: a slack and a load bus joined by a line, with one generator.
std::string two_bus(const std::string& extra_transformer = "",
                    const std::string& gen_tail = "0.0, 0.0, 1.0, 1, 100.0") {
    return "0, 100.00, 33, 0, 0, 60.00 / test\ntitle one\ntitle two\n"
           "1,'A', 138.0, 3, 1, 1, 1, 1.00, 0.0, 1.1, 0.9, 1.1, 0.9\n"
           "2,'B', 138.0, 1, 1, 1, 1, 1.00, 0.0, 1.1, 0.9, 1.1, 0.9\n"
           "0 / END OF BUS DATA\n"
           "2,'1',1,1,1, 50.0, 10.0, 0.0, 0.0, 0.0, 0.0, 1, 1, 0\n"
           "0 / END OF LOAD DATA\n0 / END OF FIXED SHUNT DATA\n"
           "1,'1', 50.0, 10.0, 100.0, -100.0, 1.0, 0, 100.0, 0.0, 0.25, " +
           gen_tail +
           ", 200.0, 0.0\n"
           "0 / END OF GENERATOR DATA\n"
           "1, 2,'1', 0.01, 0.1, 0.02, 100, 100, 100, 0, 0, 0, 0, 1\n"
           "0 / END OF BRANCH DATA\n" +
           extra_transformer + "0 / END OF TRANSFORMER DATA\nQ\n";
}

}  // namespace

TEST(PsseRaw, ReadsKundurIntoTheMatpowerModel) {
    PG_REQUIRE_SHARED_CASES(cases);
    const pg::grid::PsseCase p = pg::grid::read_psse_raw(cases / "andes/kundur.raw");
    const pg::grid::Case& c = p.c;
    EXPECT_EQ(c.buses.size(), 10u);
    EXPECT_EQ(c.generators.size(), 4u);
    EXPECT_EQ(c.branches.size(), 15u);  // 11 lines and 4 transformers, in that order
    EXPECT_EQ(c.branches[8].f_bus, 8);
    EXPECT_EQ(c.branches[8].t_bus, 9);
    EXPECT_EQ(c.branches[8].circuit, "2");
    EXPECT_EQ(c.branches[11].f_bus, 1);  // the first transformer, 1-5
    EXPECT_DOUBLE_EQ(c.branches[11].x_pu, 0.012);
    EXPECT_DOUBLE_EQ(c.generators[0].mbase_mva, 900.0);
    EXPECT_DOUBLE_EQ(c.generators[0].zsource_x_pu, 0.25);
    EXPECT_EQ(c.generators[0].id, "1");
    EXPECT_DOUBLE_EQ(c.buses[c.bus_index(7)].pd_mw, 1159.0);
    EXPECT_DOUBLE_EQ(p.base_frequency_hz, 60.0);
}

// Each RAW file stores the voltages of PSS/E's (or ANDES's) solved power flow, rounded to
// 5 decimals of pu and 4 of a degree; our Newton power flow of the case read from it must
// land on them to that rounding (plus 1e-4 pu / 0.01 deg for the solvers' own tolerance).
// ieee14 and wecc were solved with the machines' reactive limits (ieee14's four PV machines
// end at a limit), so they are solved with enforce_q_limits. Not ieee39: its stored voltages
// are not a solution of its own data (machine 31 sits at QT with its bus at 0.906 pu, and
// the angles differ by 13 degrees from any flow of its dispatch).
TEST(PsseRaw, PowerFlowOfEachCaseReproducesItsStoredSolution) {
    PG_REQUIRE_SHARED_CASES(cases);
    const std::pair<const char*, bool> runs[] = {{"andes/kundur.raw", false},
                                                 {"andes/npcc.raw", false},
                                                 {"dynamics/psse_tgov1/ThreeBusMulti.raw", false},
                                                 {"andes/ieee14.raw", true},
                                                 {"andes/wecc.raw", true}};
    for (const auto& [name, limits] : runs) {
        SCOPED_TRACE(name);
        const pg::grid::PsseCase p = pg::grid::read_psse_raw(cases / name);
        pg::grid::AcPowerFlowOptions o;
        o.enforce_q_limits = limits;
        const auto r = pg::grid::solve_ac_power_flow(p.c, o);
        ASSERT_TRUE(r.converged);
        double dv = 0.0, da = 0.0;
        const double ref_angle = p.c.buses[0].va_deg - r.va_deg[0];
        for (std::size_t i = 0; i < p.c.buses.size(); ++i) {
            dv = std::max(dv, std::abs(r.vm_pu[i] - p.c.buses[i].vm_pu));
            da = std::max(da, std::abs(r.va_deg[i] + ref_angle - p.c.buses[i].va_deg));
        }
        EXPECT_LT(dv, 1e-4);
        EXPECT_LT(da, 1e-2);
        if (limits) {  // every machine inside its range, or at a limit it is held at
            for (std::size_t g = 0; g < p.c.generators.size(); ++g) {
                const auto& gen = p.c.generators[g];
                if (!gen.in_service) continue;
                EXPECT_LE(r.qg_mvar[g], gen.qmax_mvar + 1e-6);
                EXPECT_GE(r.qg_mvar[g], gen.qmin_mvar - 1e-6) << gen.bus;
            }
        }
    }
}

TEST(PsseRaw, ErrorsNameFileLineRecordAndField) {
    EXPECT_NE(error_of([] {
                  parse_psse_raw("0, 100.0, 31, 0, 0, 60\na\nb\n0\nQ\n", "old.raw");
              }).find("old.raw:1: header: REV = 31 is not read"),
              std::string::npos);
    const std::string bad_number = two_bus("", "0.0, 0.0, 1.0, x1, 100.0");
    EXPECT_NE(error_of([&] {
                  parse_psse_raw(bad_number, "g.raw");
              }).find("g.raw:10: generator record: field 15 (STAT) = 'x1' is not a number"),
              std::string::npos);
    const std::string three_winding = two_bus("1, 2, 3,'1',1,1,1, 0, 0, 2,'T',1\n");
    EXPECT_NE(error_of([&] {
                  parse_psse_raw(three_winding, "t.raw");
              }).find("t.raw:14: transformer 1-2-3: three-winding transformers are not modelled"),
              std::string::npos);
    const std::string step_up = two_bus("", "0.0, 0.1, 1.0, 1, 100.0");
    EXPECT_NE(error_of([&] {
                  parse_psse_raw(step_up, "s.raw");
              }).find("generator 1 '1': a step-up transformer"),
              std::string::npos);
    EXPECT_NO_THROW(parse_psse_raw(two_bus(), "ok.raw"));
}

// A transformer given in kV (CW = 2) on its own base (CZ = 2), loads with constant-current
// and admittance parts, a fixed and a switched shunt, by hand: ratio (140/138) / (13.5/13.8),
// X = 0.1 * 100/50 * (13.5/13.8)^2 on the system base, shunts 0.5 + j(10 + 5) at bus 3.
TEST(PsseRaw, ConvertsTransformerCodesLoadPartsAndShunts) {
    const auto p =
        pg::grid::read_psse_raw(pg::testing::source_dir() / "tests/fuzz/corpus/psse/three_bus.raw");
    const pg::grid::Branch& t = p.c.branches.at(1);
    const double t2 = 13.5 / 13.8;
    EXPECT_NEAR(t.tap, (140.0 / 138.0) / t2, 1e-12);
    EXPECT_NEAR(t.x_pu, 0.1 * 2.0 * t2 * t2, 1e-12);
    EXPECT_NEAR(t.r_pu, 0.001 * 2.0 * t2 * t2, 1e-12);
    EXPECT_DOUBLE_EQ(t.shift_deg, 5.0);
    const pg::grid::Bus& b2 = p.c.buses[1];
    EXPECT_DOUBLE_EQ(b2.pd_mw, 51.0);    // PL + IP
    EXPECT_DOUBLE_EQ(b2.qd_mvar, 10.5);  // QL + IQ
    // YP + jYQ and the transformer's magnetizing admittance 0.001 - j0.01 pu at its I bus;
    // the line's shunt 0.01 + j0.02 pu at its I bus, bus 1.
    EXPECT_NEAR(b2.gs_mw, 2.0 + 0.1, 1e-12);
    EXPECT_NEAR(b2.bs_mvar, -1.0 - 1.0, 1e-12);
    EXPECT_NEAR(p.c.buses[0].gs_mw, 1.0, 1e-12);
    EXPECT_NEAR(p.c.buses[0].bs_mvar, 2.0, 1e-12);
    EXPECT_NEAR(p.c.buses[2].gs_mw, 0.5, 1e-12);
    EXPECT_NEAR(p.c.buses[2].bs_mvar, 15.0, 1e-12);
    ASSERT_EQ(p.warnings.size(), 2u);  // the constant-current part and the switched shunt
}

TEST(PsseRaw, AnIslandWithoutASlackIsRefusedByThePowerFlow) {
    // Bus 3 hangs off bus 4 with no generator and no branch to the rest.
    std::string raw = two_bus();
    raw.replace(raw.find("0 / END OF BUS DATA"), 0,
                "3,'C', 138.0, 1, 1, 1, 1, 1.0, 0.0, 1.1, 0.9, 1.1, 0.9\n"
                "4,'D', 138.0, 1, 1, 1, 1, 1.0, 0.0, 1.1, 0.9, 1.1, 0.9\n");
    raw.replace(raw.find("0 / END OF BRANCH DATA"), 0,
                "3, 4,'1', 0.01, 0.1, 0.0, 100, 100, 100, 0, 0, 0, 0, 1\n");
    const pg::grid::PsseCase p = parse_psse_raw(raw, "island.raw");
    const std::string e = error_of([&] { pg::grid::solve_ac_power_flow(p.c); });
    EXPECT_NE(e.find("island.raw: an island of 2 bus(es) (3, 4"), std::string::npos) << e;
    EXPECT_NE(e.find("has no reference (type 3) bus"), std::string::npos) << e;
}

TEST(Dyr, BindsKundursMachinesExcitersGovernorsAndItsToggle) {
    PG_REQUIRE_SHARED_CASES(cases);
    const auto p = pg::grid::read_psse_raw(cases / "andes/kundur.raw");
    const auto m =
        pg::phasor::bind_dynamic_models(p.c, pg::phasor::read_dyr(cases / "andes/kundur_full.dyr"));
    ASSERT_EQ(m.plants.size(), 4u);
    for (const auto& plant : m.plants) {
        EXPECT_TRUE(std::holds_alternative<pg::phasor::Genrou>(plant.machine));
        EXPECT_TRUE(std::holds_alternative<pg::phasor::Exdc2>(plant.exciter));
        EXPECT_TRUE(std::holds_alternative<pg::phasor::Tgov1>(plant.governor));
    }
    EXPECT_DOUBLE_EQ(std::get<pg::phasor::Genrou>(m.plants[2].machine).h_s, 6.175);
    EXPECT_DOUBLE_EQ(std::get<pg::phasor::Exdc2>(m.plants[0].exciter).kf, 0.0754);
    ASSERT_EQ(m.toggles.size(), 1u);
    EXPECT_EQ(m.toggles[0].branch, 8);  // Line_8: the second 8-9 circuit
    EXPECT_DOUBLE_EQ(m.toggles[0].t_s, 2.0);
}

TEST(Dyr, RefusesWhatItCannotBindNamingTheLine) {
    const std::string raw = two_bus();
    const pg::grid::Case c = parse_psse_raw(raw, "two.raw").c;
    auto bind = [&](const std::string& dyr) {
        return error_of(
            [&] { pg::phasor::bind_dynamic_models(c, pg::phasor::parse_dyr(dyr, "t.dyr")); });
    };
    const std::string genrou =
        "1 'GENROU' 1 8.0 0.03 0.4 0.05 6.5 0.0 1.8 1.7 0.3 0.55 0.25 0.06 0.0 0.0 /\n";
    EXPECT_EQ(bind(genrou), "");
    EXPECT_NE(bind(genrou + "\n1 'IEEEST' 1 1 2 3 /\n")
                  .find("t.dyr:3: IEEEST at bus 1 machine '1': model IEEEST is not supported"),
              std::string::npos);
    EXPECT_NE(bind("1 'GENROU' 1 8.0 0.03 /\n").find("has 2 parameters; GENROU takes 14"),
              std::string::npos);
    EXPECT_NE(bind("1 'GENROU' 1 8.0 0.03 0.4 0.05 -6.5 0.0 1.8 1.7 0.3 0.55 0.25 0.06 0 0 /\n")
                  .find("H = -6.5 violates H >0"),
              std::string::npos);
    EXPECT_NE(bind("2 'GENROU' 1 8.0 0.03 0.4 0.05 6.5 0.0 1.8 1.7 0.3 0.55 0.25 0.06 0 0 /\n")
                  .find("no in-service generator of two.raw has bus 2 and id '1'"),
              std::string::npos);
    EXPECT_NE(bind("1 'TGOV1' 1 0.05 0.5 1.0 0.0 2.1 7.0 0.0 /\n").find("has no machine model"),
              std::string::npos);
    EXPECT_NE(bind("").find("generator at bus 1 id '1'"), std::string::npos);
    EXPECT_NE(error_of([] {
                  pg::phasor::parse_dyr("1 'GENROU' 1 8.0\n", "u.dyr");
              }).find("u.dyr:1: the last DYR record ('GENROU' ...) is not ended by '/'"),
              std::string::npos);
    // With --skip-unsupported the stabilizer is dropped with a warning.
    pg::phasor::DynamicModelOptions skip;
    skip.skip_unsupported = true;
    const auto m = pg::phasor::bind_dynamic_models(
        c, pg::phasor::parse_dyr(genrou + "1 'IEEEST' 1 1 2 3 /\n", "t.dyr"), skip);
    ASSERT_EQ(m.warnings.size(), 1u);
    EXPECT_NE(m.warnings[0].find("IEEEST"), std::string::npos);
}

// Each model's field list is its record: the count the binder asks for is PSS/E's, and the
// k-th number of a record lands in the k-th field the model visits.
TEST(Dyr, EveryModelTakesPsseParameterCount) {
    const pg::grid::Case c = parse_psse_raw(two_bus(), "two.raw").c;
    const std::string genrou =
        "1 'GENROU' 1 8.0 0.03 0.4 0.05 6.5 0.0 1.8 1.7 0.3 0.55 0.25 0.06 0.0 0.0 /\n";
    const std::vector<std::pair<std::string, int>> counts = {
        {"GENCLS", 2}, {"GENROU", 14}, {"EXDC2", 16}, {"IEEEX1", 16}, {"ESAC1A", 19},
        {"SEXS", 6},   {"EXST1", 12},  {"TGOV1", 7},  {"IEEEG1", 22}};
    std::vector<std::string> names;
    for (const auto& [model, n] : counts) {
        names.push_back(model);
        const bool machine = model == "GENCLS" || model == "GENROU";
        const std::string dyr = (machine ? "" : genrou) + "1 '" + model + "' 1 1.0 /\n";
        const std::string e = error_of(
            [&] { pg::phasor::bind_dynamic_models(c, pg::phasor::parse_dyr(dyr, "t.dyr")); });
        EXPECT_NE(e.find(model + " at bus 1 machine '1': has 1 parameters; " + model + " takes " +
                         std::to_string(n)),
                  std::string::npos)
            << e;
    }
    EXPECT_EQ(pg::phasor::supported_dyr_models(), names);
}

TEST(Dyr, ReadsARecordInItsModelsFieldOrderAndChecksItsRules) {
    const pg::grid::Case c = parse_psse_raw(two_bus(), "two.raw").c;
    const std::string genrou =
        "1 'GENROU' 1 8.0 0.03 0.4 0.05 6.5 0.0 1.8 1.7 0.3 0.55 0.25 0.06 0.0 0.0 /\n";
    auto bind = [&](const std::string& dyr) {
        return pg::phasor::bind_dynamic_models(c, pg::phasor::parse_dyr(dyr, "t.dyr"));
    };
    auto error = [&](const std::string& dyr) { return error_of([&] { bind(dyr); }); };
    // IEEEX1 reads into EXDC2, its sixteen numbers in order.
    const auto m =
        bind(genrou + "1 'IEEEX1' 1 0.02 400 0.04 1 1 7.3 -7.3 1 0.8 0.03 1 0 2.5 0.1 3.5 0.3 /\n");
    const auto& ex = std::get<pg::phasor::Exdc2>(m.plants[0].exciter);
    EXPECT_EQ(m.plants[0].exciter_line, 2);
    EXPECT_EQ(ex.tr_s, 0.02);
    EXPECT_EQ(ex.ka, 400.0);
    EXPECT_EQ(ex.vrmin, -7.3);
    EXPECT_EQ(ex.tf1_s, 1.0);
    EXPECT_EQ(ex.se2, 0.3);
    const auto& g = std::get<pg::phasor::Genrou>(m.plants[0].machine);
    EXPECT_EQ(g.td0p_s, 8.0);
    EXPECT_EQ(g.xdpp, 0.25);
    EXPECT_EQ(g.xl, 0.06);
    // A parameter's own rule, then a rule between parameters, each with file:line and record.
    EXPECT_NE(error("1 'GENCLS' 1 3.0 -1 /\n")
                  .find("t.dyr:1: GENCLS at bus 1 machine '1': D = -1 "
                        "violates D >=0"),
              std::string::npos);
    EXPECT_NE(error(genrou + "1 'SEXS' 1 0.1 10 100 0.05 5 0 /\n")
                  .find("t.dyr:2: SEXS at bus 1 machine '1': EMAX < EMIN"),
              std::string::npos);
    EXPECT_NE(error("1 'GENROU' 1 8.0 0.03 0.4 0.05 6.5 0.0 1.8 1.7 0.3 0.55 0.35 0.06 0 0 /\n")
                  .find("the reactances violate Xl < X''d < X'd <= Xd"),
              std::string::npos);
    EXPECT_NE(error("1 'GENCLS' 1 3.0 0 /\n1 'SEXS' 1 0.1 10 100 0.05 0 5 /\n")
                  .find("a classical machine (GENCLS) has no field winding for an exciter"),
              std::string::npos);
    EXPECT_NE(error(genrou + "1 'IEEEG1' 1 2 0 20 0 0 0.1 0.5 -0.5 1 0 0.3 0.3 0 0 0.4 0 0 0.3 "
                             "0 0 0.3 0 /\n")
                  .find("a second (low-pressure) machine JBUS, M is not modelled"),
              std::string::npos);
}

// docs/dynamics.md's parameter tables are generated from the field lists: the page must
// hold them as they are now, so that a parameter added to a model and not documented fails
// here.
TEST(Dyr, DocsDynamicsMdHoldsTheGeneratedParameterTables) {
    const std::string doc = pg::testing::slurp(pg::testing::source_dir() / "docs/dynamics.md");
    const std::string begin = "<!-- parameter tables: generated by dyr_parameter_tables() -->\n";
    const std::string end = "<!-- end of parameter tables -->";
    const auto b = doc.find(begin), e = doc.find(end);
    ASSERT_NE(b, std::string::npos) << "docs/dynamics.md lacks the tables' begin marker";
    ASSERT_NE(e, std::string::npos) << "docs/dynamics.md lacks the tables' end marker";
    const std::string tables = pg::phasor::dyr_parameter_tables();
    EXPECT_TRUE(doc.substr(b + begin.size(), e - b - begin.size()) == tables)
        << "paste these tables between the markers:\n"
        << tables;
    EXPECT_NE(tables.find("| 5 | `H` | s | `>0` | inertia constant |"), std::string::npos);
}
