// SPDX-License-Identifier: MIT
#include "packetgrid/phasor/dynamic_models.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <map>

#include "packetgrid/core/errors.hpp"

namespace packetgrid::phasor {

namespace {

// Reads a record's parameters in DYR order into named fields, checking each rule.
class ParamReader {
  public:
    ParamReader(const DyrRecord& r, const std::string& file, std::size_t count)
        : r_(r), file_(file) {
        if (r.params.size() != count)
            fail(fmt::format("has {} parameters; {} takes {}", r.params.size(), r.model, count));
    }
    // The next parameter; `rule` is one of ">0", ">=0", "any".
    double next(const char* field, const char* rule = "any") {
        const double v = r_.params[k_++];
        const std::string_view ru(rule);
        if ((ru == ">0" && !(v > 0.0)) || (ru == ">=0" && !(v >= 0.0)))
            fail(fmt::format("{} = {} violates {} {}", field, v, field, rule));
        return v;
    }
    [[noreturn]] void fail(const std::string& what) const {
        throw core::ConfigError(fmt::format("{}:{}: {} at bus {} machine '{}': {}", file_, r_.line,
                                            r_.model, r_.bus, r_.id, what));
    }

  private:
    const DyrRecord& r_;
    const std::string& file_;
    std::size_t k_ = 0;
};

Genrou read_genrou(ParamReader p) {
    Genrou g;
    g.td0p_s = p.next("T'do", ">0");
    g.td0pp_s = p.next("T''do", ">0");
    g.tq0p_s = p.next("T'qo", ">0");
    g.tq0pp_s = p.next("T''qo", ">0");
    g.h_s = p.next("H", ">0");
    g.d_pu = p.next("D", ">=0");
    g.xd = p.next("Xd", ">0");
    g.xq = p.next("Xq", ">0");
    g.xdp = p.next("X'd", ">0");
    g.xqp = p.next("X'q", ">0");
    g.xdpp = p.next("X''d", ">0");
    g.xl = p.next("Xl", ">=0");
    g.s10 = p.next("S(1.0)", ">=0");
    g.s12 = p.next("S(1.2)", ">=0");
    // The reactances' order that the model's coefficients (x'd - xl in denominators) need.
    if (!(g.xl < g.xdpp && g.xdpp < g.xdp && g.xdp <= g.xd && g.xdpp < g.xqp && g.xqp <= g.xq))
        p.fail("the reactances violate Xl < X''d < X'd <= Xd and X''d < X'q <= Xq");
    if (g.s10 > 0.0 && g.s12 <= g.s10) p.fail("S(1.2) must exceed S(1.0) when S(1.0) > 0");
    return g;
}

Exdc2 read_exdc2(ParamReader p) {
    Exdc2 e;
    e.tr_s = p.next("TR", ">=0");
    e.ka = p.next("KA", ">0");
    e.ta_s = p.next("TA", ">=0");
    e.tb_s = p.next("TB", ">=0");
    e.tc_s = p.next("TC", ">=0");
    e.vrmax = p.next("VRMAX");
    e.vrmin = p.next("VRMIN");
    e.ke = p.next("KE");
    e.te_s = p.next("TE", ">0");
    e.kf = p.next("KF", ">=0");
    e.tf1_s = p.next("TF1", ">0");
    e.sw = p.next("SWITCH");
    e.e1 = p.next("E1", ">=0");
    e.se1 = p.next("SE(E1)", ">=0");
    e.e2 = p.next("E2", ">=0");
    e.se2 = p.next("SE(E2)", ">=0");
    if (e.vrmax < e.vrmin) p.fail("VRMAX < VRMIN");
    return e;
}

Esac1a read_esac1a(ParamReader p) {
    Esac1a e;
    e.tr_s = p.next("TR", ">=0");
    e.tb_s = p.next("TB", ">=0");
    e.tc_s = p.next("TC", ">=0");
    e.ka = p.next("KA", ">0");
    e.ta_s = p.next("TA", ">=0");
    e.vamax = p.next("VAMAX");
    e.vamin = p.next("VAMIN");
    e.te_s = p.next("TE", ">0");
    e.kf = p.next("KF", ">=0");
    e.tf_s = p.next("TF", ">0");
    e.kc = p.next("KC", ">=0");
    e.kd = p.next("KD", ">=0");
    e.ke = p.next("KE");
    e.e1 = p.next("E1", ">=0");
    e.se1 = p.next("SE(E1)", ">=0");
    e.e2 = p.next("E2", ">=0");
    e.se2 = p.next("SE(E2)", ">=0");
    e.vrmax = p.next("VRMAX");
    e.vrmin = p.next("VRMIN");
    if (e.vamax < e.vamin) p.fail("VAMAX < VAMIN");
    if (e.vrmax < e.vrmin) p.fail("VRMAX < VRMIN");
    return e;
}

Sexs read_sexs(ParamReader p) {
    Sexs e;
    e.ta_tb = p.next("TA/TB", ">=0");
    e.tb_s = p.next("TB", ">=0");
    e.k = p.next("K", ">0");
    e.te_s = p.next("TE", ">=0");
    e.emin = p.next("EMIN");
    e.emax = p.next("EMAX");
    if (e.emax < e.emin) p.fail("EMAX < EMIN");
    return e;
}

Exst1 read_exst1(ParamReader p) {
    Exst1 e;
    e.tr_s = p.next("TR", ">=0");
    e.vimax = p.next("VIMAX");
    e.vimin = p.next("VIMIN");
    e.tc_s = p.next("TC", ">=0");
    e.tb_s = p.next("TB", ">=0");
    e.ka = p.next("KA", ">0");
    e.ta_s = p.next("TA", ">=0");
    e.vrmax = p.next("VRMAX");
    e.vrmin = p.next("VRMIN");
    e.kc = p.next("KC", ">=0");
    e.kf = p.next("KF", ">=0");
    e.tf_s = p.next("TF", ">0");
    if (e.vimax < e.vimin) p.fail("VIMAX < VIMIN");
    if (e.vrmax < e.vrmin) p.fail("VRMAX < VRMIN");
    return e;
}

Tgov1 read_tgov1(ParamReader p) {
    Tgov1 g;
    g.r_pu = p.next("R", ">0");
    g.t1_s = p.next("T1", ">=0");
    g.vmax = p.next("VMAX");
    g.vmin = p.next("VMIN");
    g.t2_s = p.next("T2", ">=0");
    g.t3_s = p.next("T3", ">=0");
    g.dt = p.next("Dt", ">=0");
    if (g.vmax < g.vmin) p.fail("VMAX < VMIN");
    return g;
}

Ieeeg1 read_ieeeg1(ParamReader p, const DyrRecord& r) {
    Ieeeg1 g;
    const double jbus = p.next("JBUS"), m = p.next("M");
    g.k = p.next("K", ">=0");
    g.t1_s = p.next("T1", ">=0");
    g.t2_s = p.next("T2", ">=0");
    g.t3_s = p.next("T3", ">0");
    g.uo = p.next("Uo");
    g.uc = p.next("Uc");
    g.pmax = p.next("PMAX");
    g.pmin = p.next("PMIN");
    g.t4_s = p.next("T4", ">=0");
    g.k1 = p.next("K1");
    g.k2 = p.next("K2");
    g.t5_s = p.next("T5", ">=0");
    g.k3 = p.next("K3");
    g.k4 = p.next("K4");
    g.t6_s = p.next("T6", ">=0");
    g.k5 = p.next("K5");
    g.k6 = p.next("K6");
    g.t7_s = p.next("T7", ">=0");
    g.k7 = p.next("K7");
    g.k8 = p.next("K8");
    if ((jbus != 0.0 && jbus != r.bus) || m != 0.0)
        p.fail("a second (low-pressure) machine JBUS, M is not modelled; set both to 0");
    if (g.pmax < g.pmin) p.fail("PMAX < PMIN");
    if (g.uo < g.uc) p.fail("Uo < Uc");
    if (g.k1 + g.k3 + g.k5 + g.k7 <= 0.0) p.fail("K1 + K3 + K5 + K7 must be positive");
    return g;
}

}  // namespace

std::vector<std::string> supported_dyr_models() {
    return {"GENCLS", "GENROU", "EXDC2", "IEEEX1", "ESAC1A", "SEXS", "EXST1", "TGOV1", "IEEEG1"};
}

DynamicModels bind_dynamic_models(const grid::Case& c,
                                  const DyrFile& dyr,
                                  const DynamicModelOptions& options) {
    const std::string file = dyr.source.string();
    DynamicModels out;
    out.static_generators = options.static_generators;
    std::map<std::pair<int, std::string>, int> gen_of;  // (bus, id) -> generator row
    for (std::size_t g = 0; g < c.generators.size(); ++g)
        if (c.generators[g].in_service)
            gen_of.emplace(std::pair{c.generators[g].bus, c.generators[g].id}, static_cast<int>(g));
    std::map<int, int> plant_of;  // generator row -> plant
    auto fail = [&](const DyrRecord& r, const std::string& what) {
        throw core::ConfigError(fmt::format("{}:{}: {} at bus {} machine '{}': {}", file, r.line,
                                            r.model, r.bus, r.id, what));
    };
    auto generator = [&](const DyrRecord& r) {
        const auto it = gen_of.find({r.bus, r.id});
        if (it == gen_of.end())
            fail(r, fmt::format("no in-service generator of {} has bus {} and id '{}'",
                                c.source.string(), r.bus, r.id));
        return it->second;
    };
    // Machines first, so exciter and governor records may come before their machine's.
    for (const DyrRecord& r : dyr.records) {
        if (r.model != "GENCLS" && r.model != "GENROU") continue;
        const int g = generator(r);
        if (plant_of.count(g)) fail(r, "the generator already has a machine model");
        PlantModel p;
        p.generator = g;
        p.name = fmt::format("{}_{}", r.bus, r.id);
        p.line = r.line;
        if (r.model == "GENCLS") {
            ParamReader pr(r, file, 2);
            Gencls m;
            m.h_s = pr.next("H", ">=0");
            m.d_pu = pr.next("D", ">=0");
            if (!(c.generators[static_cast<std::size_t>(g)].zsource_x_pu > 0.0))
                pr.fail(
                    "GENCLS needs the generator's source reactance ZX > 0 (RAW generator "
                    "record); this case gives none");
            p.machine = m;
        } else {
            p.machine = read_genrou(ParamReader(r, file, 14));
        }
        plant_of[g] = static_cast<int>(out.plants.size());
        out.plants.push_back(std::move(p));
    }
    for (const DyrRecord& r : dyr.records) {
        if (r.model == "GENCLS" || r.model == "GENROU") continue;
        const bool exciter = r.model == "EXDC2" || r.model == "IEEEX1" || r.model == "ESAC1A" ||
                             r.model == "SEXS" || r.model == "EXST1";
        const bool governor = r.model == "TGOV1" || r.model == "IEEEG1";
        if (!exciter && !governor) {
            if (!options.skip_unsupported)
                fail(r, fmt::format("model {} is not supported (supported: {}); --skip-unsupported "
                                    "runs without it",
                                    r.model, fmt::join(supported_dyr_models(), ", ")));
            out.warnings.push_back(
                fmt::format("{}:{}: {} at bus {} machine '{}' skipped (not "
                            "supported)",
                            file, r.line, r.model, r.bus, r.id));
            continue;
        }
        const int g = generator(r);
        const auto it = plant_of.find(g);
        if (it == plant_of.end()) fail(r, "the generator has no machine model (GENROU, GENCLS)");
        PlantModel& p = out.plants[static_cast<std::size_t>(it->second)];
        if (exciter && std::holds_alternative<Gencls>(p.machine))
            fail(r, "a classical machine (GENCLS) has no field winding for an exciter");
        if (exciter) {
            if (!std::holds_alternative<std::monostate>(p.exciter))
                fail(r, "the machine already has an exciter");
            p.exciter_line = r.line;
            if (r.model == "EXDC2" || r.model == "IEEEX1")
                p.exciter = read_exdc2(ParamReader(r, file, 16));
            else if (r.model == "ESAC1A")
                p.exciter = read_esac1a(ParamReader(r, file, 19));
            else if (r.model == "SEXS")
                p.exciter = read_sexs(ParamReader(r, file, 6));
            else
                p.exciter = read_exst1(ParamReader(r, file, 12));
        } else {
            if (!std::holds_alternative<std::monostate>(p.governor))
                fail(r, "the machine already has a governor");
            p.governor_line = r.line;
            if (r.model == "TGOV1")
                p.governor = read_tgov1(ParamReader(r, file, 7));
            else
                p.governor = read_ieeeg1(ParamReader(r, file, 22), r);
        }
    }
    for (std::size_t g = 0; g < c.generators.size(); ++g)
        if (c.generators[g].in_service && !plant_of.count(static_cast<int>(g)) &&
            std::find(out.static_generators.begin(), out.static_generators.end(),
                      static_cast<int>(g)) == out.static_generators.end())
            throw core::ConfigError(fmt::format(
                "{}: generator at bus {} id '{}' ({}) has no machine model in the DYR file", file,
                c.generators[g].bus, c.generators[g].id, c.where(c.generators[g].line)));
    for (const DyrToggle& t : dyr.toggles) {
        const std::string prefix = "Line_";
        const bool line_model = t.model == "Line" || t.model == "LINE";
        int k = -1;
        if (line_model && t.device.rfind(prefix, 0) == 0) {
            try {
                k = std::stoi(t.device.substr(prefix.size()));
            } catch (const std::exception&) {
                k = -1;
            }
        }
        if (k < 0 || k >= static_cast<int>(c.branches.size()))
            throw core::ConfigError(fmt::format(
                "{}:{}: Toggle of '{} {}': only lines Line_0 .. Line_{} (case order) can be "
                "toggled",
                file, t.line, t.model, t.device, c.branches.size() - 1));
        if (!(t.t_s > 0.0))
            throw core::ConfigError(fmt::format(
                "{}:{}: Toggle at t = {} s; events must come after t = 0", file, t.line, t.t_s));
        out.toggles.push_back({t.t_s, k, t.line});
    }
    return out;
}

}  // namespace packetgrid::phasor
