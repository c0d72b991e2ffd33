// SPDX-License-Identifier: MIT
#include "packetgrid/phasor/detail/plant_init.hpp"

#include <fmt/format.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <string_view>

#include "packetgrid/core/errors.hpp"

namespace packetgrid::phasor::detail {

namespace {

using Complex = std::complex<double>;
constexpr double kInf = std::numeric_limits<double>::infinity();

QuadraticSaturation fit_saturation(
    double e1, double se1, double e2, double se2, const std::string& who) {
    QuadraticSaturation s;
    if (!(e1 * se1 > 0.0) || !(e2 * se2 > 0.0)) return s;  // a zero point: no saturation
    const double a = std::sqrt(se1 * e1 / (se2 * e2));
    if (std::abs(a - 1.0) < 1e-12 || e1 == e2)
        throw core::ConfigError(
            fmt::format("{}: the saturation points ({}, {}) and ({}, {}) admit no quadratic fit",
                        who, e1, se1, e2, se2));
    s.a = e2 - (e1 - e2) / (a - 1.0);
    s.b = se2 * e2 * (a - 1.0) * (a - 1.0) / ((e1 - e2) * (e1 - e2));
    return s;
}

void add_windup(CompiledPlant& p, int state, double lo, double hi) {
    p.windup[static_cast<std::size_t>(p.n_windup++)] = {state, lo, hi};
}

[[noreturn]] void limit_violation(
    const CompiledPlant& p, const char* model, const char* what, double v, double lo, double hi) {
    const bool governor = std::string_view(model) == "TGOV1" || std::string_view(model) == "IEEEG1";
    throw core::ConfigError(fmt::format(
        "machine {} (DYR line {}): its initial {} {} = {:.6g} lies outside [{:.6g}, {:.6g}]; "
        "the power flow asks more of it than its limits allow",
        p.model.name, governor ? p.model.governor_line : p.model.exciter_line, model, what, v, lo,
        hi));
}

void check_within(
    const CompiledPlant& p, const char* model, const char* what, double v, double lo, double hi) {
    const double slack = 1e-9 * std::max(1.0, std::abs(v));
    if (v < lo - slack || v > hi + slack) limit_violation(p, model, what, v, lo, hi);
}

void initialize_exciter(CompiledPlant& p, double vf0, double ifd0, double vt0, double* x) {
    const int e = p.exciter_first;
    if (const auto* ex = std::get_if<Exdc2>(&p.model.exciter)) {
        const double vp = vf0;  // the output is omega * vp and omega = 1
        const double vr = (ex->ke + p.exciter_sat(vp)) * vp;
        check_within(p, "EXDC2", "regulator output VR", vr, ex->vrmin, ex->vrmax);
        const double vi = vr / ex->ka;
        x[e] = vt0;
        x[e + 1] = vi;
        x[e + 2] = vr;
        x[e + 3] = vp;
        x[e + 4] = vp;
        p.vref = vi + vt0;
    } else if (const auto* ac = std::get_if<Esac1a>(&p.model.exciter)) {
        // VE from EFD = VE FEX(KC IFD / VE), by Newton on VE (FEX is 1 when KC = 0).
        double ve = vf0;
        for (int it = 0; it < 50 && ac->kc > 0.0; ++it) {
            const double h = 1e-7 * std::max(1.0, ve);
            auto r = [&](double v) { return v * rectifier_fex(ac->kc * ifd0 / v) - vf0; };
            const double step = r(ve) / ((r(ve + h) - r(ve - h)) / (2 * h));
            ve -= step;
            if (std::abs(step) < 1e-13) break;
        }
        const double vfe = ac->kd * ifd0 + (ac->ke + p.exciter_sat(ve)) * ve;
        check_within(p, "ESAC1A", "regulator output VR", vfe, ac->vrmin, ac->vrmax);
        check_within(p, "ESAC1A", "amplifier output VA", vfe, ac->vamin, ac->vamax);
        const double verr = vfe / ac->ka;
        x[e] = vt0;
        x[e + 1] = verr;
        x[e + 2] = vfe;
        x[e + 3] = ve;
        x[e + 4] = vfe;
        p.vref = verr + vt0;
    } else if (const auto* sx = std::get_if<Sexs>(&p.model.exciter)) {
        check_within(p, "SEXS", "field voltage EFD", vf0, sx->emin, sx->emax);
        const double verr = vf0 / sx->k;
        x[e] = verr;
        x[e + 1] = vf0;
        p.vref = verr + vt0;
    } else if (const auto* st = std::get_if<Exst1>(&p.model.exciter)) {
        check_within(p, "EXST1", "field voltage EFD", vf0, vt0 * st->vrmin,
                     vt0 * st->vrmax - st->kc * ifd0);
        const double vi = vf0 / st->ka;
        check_within(p, "EXST1", "error signal VI", vi, st->vimin, st->vimax);
        x[e] = vt0;
        x[e + 1] = vi;
        x[e + 2] = vf0;
        x[e + 3] = vf0;
        p.vref = vi + vt0;
    }
    p.vf_fixed = vf0;
}

void initialize_governor(CompiledPlant& p, double tm0, double* x) {
    const int k = p.governor_first;
    if (const auto* tg = std::get_if<Tgov1>(&p.model.governor)) {
        check_within(p, "TGOV1", "valve position", tm0, tg->vmin, tg->vmax);
        x[k] = tm0;
        x[k + 1] = tm0;
        p.pref = tm0 * tg->r_pu;
    } else if (const auto* ie = std::get_if<Ieeeg1>(&p.model.governor)) {
        const double gv = tm0 / (ie->k1 + ie->k3 + ie->k5 + ie->k7);
        check_within(p, "IEEEG1", "gate position", gv, ie->pmin, ie->pmax);
        x[k] = 0.0;
        for (int j = 1; j < 6; ++j) x[k + j] = gv;
        p.pref = gv;
    }
    p.tm_fixed = tm0;
}

}  // namespace

CompiledPlant compile_plant(const PlantModel& model, const grid::Case& c, double frequency_hz) {
    CompiledPlant p;
    p.model = model;
    const grid::Generator& gen = c.generators[static_cast<std::size_t>(model.generator)];
    p.bus = c.bus_index(gen.bus);
    p.scale = gen.mbase_mva / c.base_mva;
    p.omega_base = 2.0 * std::numbers::pi * frequency_hz;
    p.ra = gen.zsource_r_pu;
    int n = 0;
    if (std::holds_alternative<StaticSource>(model.machine)) {
        p.n_states = 1;
        p.exciter_first = p.governor_first = 1;
        p.t_const[0] = 0.0;  // algebraic: the reactive power that holds the voltage
        add_windup(p, 0, gen.qmin_mvar / gen.mbase_mva, gen.qmax_mvar / gen.mbase_mva);
        return p;
    }
    if (const auto* g = std::get_if<Genrou>(&model.machine)) {
        p.xs = g->xdpp;
        p.gd1 = (g->xdpp - g->xl) / (g->xdp - g->xl);
        p.gq1 = (g->xdpp - g->xl) / (g->xqp - g->xl);
        p.gd2 = (g->xdp - g->xdpp) / ((g->xdp - g->xl) * (g->xdp - g->xl));
        p.gq2 = (g->xqp - g->xdpp) / ((g->xqp - g->xl) * (g->xqp - g->xl));
        p.gqd = (g->xq - g->xl) / (g->xd - g->xl);
        // ANDES: S(1.2) = 0 is read as 1, so S(1.0) = 0 alone turns saturation off.
        p.machine_sat =
            fit_saturation(1.0, g->s10, 1.2, g->s12 == 0.0 ? 1.0 : g->s12, "GENROU " + model.name);
        p.t_const = {1.0, 2.0 * g->h_s, g->td0p_s, g->tq0p_s, g->td0pp_s, g->tq0pp_s};
        p.two_h_s = 2.0 * g->h_s;
        n = 6;
    } else {
        const Gencls& cls = std::get<Gencls>(model.machine);
        p.xs = gen.zsource_x_pu;
        p.t_const[0] = 1.0;
        p.t_const[1] = cls.h_s > 0.0 ? 2.0 * cls.h_s : 1.0;
        p.two_h_s = 2.0 * cls.h_s;
        n = 2;
    }
    p.exciter_first = n;
    auto times = [&](std::initializer_list<double> ts) {
        for (double t : ts) p.t_const[static_cast<std::size_t>(n++)] = t;
    };
    if (const auto* ex = std::get_if<Exdc2>(&model.exciter)) {
        times({ex->tr_s, ex->tb_s, ex->ta_s, ex->te_s, ex->tf1_s});
        add_windup(p, p.exciter_first + 2, ex->vrmin, ex->vrmax);
        p.exciter_sat = fit_saturation(ex->e1, ex->se1, ex->e2, ex->se2, "EXDC2 " + model.name);
    } else if (const auto* ac = std::get_if<Esac1a>(&model.exciter)) {
        times({ac->tr_s, ac->tb_s, ac->ta_s, ac->te_s, ac->tf_s});
        add_windup(p, p.exciter_first + 2, ac->vamin, ac->vamax);
        add_windup(p, p.exciter_first + 3, 0.0, kInf);
        p.exciter_sat = fit_saturation(ac->e1, ac->se1, ac->e2, ac->se2, "ESAC1A " + model.name);
    } else if (const auto* sx = std::get_if<Sexs>(&model.exciter)) {
        times({sx->tb_s, sx->te_s});
        add_windup(p, p.exciter_first + 1, sx->emin, sx->emax);
    } else if (const auto* st = std::get_if<Exst1>(&model.exciter)) {
        times({st->tr_s, st->tb_s, st->ta_s, st->tf_s});
    }
    p.governor_first = n;
    if (const auto* tg = std::get_if<Tgov1>(&model.governor)) {
        times({tg->t1_s, tg->t3_s});
        add_windup(p, p.governor_first, tg->vmin, tg->vmax);
    } else if (const auto* ie = std::get_if<Ieeeg1>(&model.governor)) {
        times({ie->t1_s, 1.0, ie->t4_s, ie->t5_s, ie->t6_s, ie->t7_s});
        add_windup(p, p.governor_first + 1, ie->pmin, ie->pmax);
    }
    p.n_states = n;
    return p;
}

void initialize_plant(CompiledPlant& p, Complex v, Complex s, double* x) {
    // Terminal current on the machine base.
    const Complex it = std::conj(s / p.scale / v);
    double vf0 = 0.0, tm0 = 0.0, ifd0 = 0.0;
    if (std::holds_alternative<StaticSource>(p.model.machine)) {
        p.p_static = s.real() / p.scale;
        p.v_set = std::abs(v);
        x[0] = s.imag() / p.scale;
        check_within(p, "static source", "reactive power (mBase pu)", x[0], p.windup[0].lo,
                     p.windup[0].hi);
        return;
    }
    if (const auto* g = std::get_if<Genrou>(&p.model.machine)) {
        // ANDES's GENROU initialization (after OpenIPSL): the rotor angle from the
        // subtransient flux with saturation, then the dq quantities and the four EMFs.
        const Complex zs(p.ra, g->xdpp);
        const Complex psi20 = (it + v / zs) * zs;
        const double psi_abs = std::abs(psi20), psi_arg = std::arg(psi20);
        const double se0 = p.machine_sat(psi_abs);
        const double a = psi_abs * (1.0 + se0 * p.gqd);
        const double b = std::abs(it) * (g->xdpp - g->xq);
        const double gamma = psi_arg - std::arg(it);
        const double delta0 = std::atan(b * std::cos(gamma) / (b * std::sin(gamma) - a)) + psi_arg;
        const Complex tdq = std::polar(1.0, -delta0);
        const Complex psi20_dq = psi20 * tdq;
        const Complex it_dq = std::conj(it * tdq);
        const double psi2d0 = psi20_dq.real(), psi2q0 = -psi20_dq.imag();
        const double id0 = it_dq.imag(), iq0 = it_dq.real();
        const double vd0 = psi2q0 + g->xdpp * iq0 - p.ra * id0;
        const double vq0 = psi2d0 - g->xdpp * id0 - p.ra * iq0;
        tm0 = (vq0 + p.ra * iq0) * iq0 + (vd0 + p.ra * id0) * id0;
        vf0 = (se0 + 1.0) * psi2d0 + (g->xd - g->xdpp) * id0;
        x[0] = delta0;
        x[1] = 1.0;
        x[2] = id0 * (g->xdp - g->xd) - se0 * psi2d0 + vf0;
        x[3] = iq0 * (g->xq - g->xqp) - se0 * p.gqd * psi2q0;
        x[4] = id0 * (g->xl - g->xd) - se0 * psi2d0 + vf0;
        x[5] = -iq0 * (g->xl - g->xq) - se0 * p.gqd * psi2q0;
        ifd0 = vf0;
    } else {
        const Complex e = v + Complex(p.ra, p.xs) * it;
        x[0] = std::arg(e);
        x[1] = 1.0;
        p.e1q_classical = std::abs(e);
        tm0 = (v * std::conj(it)).real() + p.ra * std::norm(it);
        vf0 = p.e1q_classical;
        ifd0 = vf0;
    }
    initialize_exciter(p, vf0, ifd0, std::abs(v), x);
    initialize_governor(p, tm0, x);
}

std::string state_name(const CompiledPlant& p, int k) {
    static const char* const genrou[] = {"delta", "omega", "e1q", "e1d", "e2d", "e2q"};
    static const char* const exdc2[] = {"vm_sensed", "lead_lag", "vr", "vp", "rate_feedback"};
    static const char* const esac1a[] = {"vm_sensed", "lead_lag", "va", "ve", "rate_feedback"};
    static const char* const sexs[] = {"lead_lag", "efd"};
    static const char* const exst1[] = {"vm_sensed", "lead_lag", "vr", "rate_feedback"};
    static const char* const tgov1[] = {"valve", "turbine"};
    static const char* const ieeeg1[] = {"speed_lead_lag", "gate", "x4", "x5", "x6", "x7"};
    if (std::holds_alternative<StaticSource>(p.model.machine)) return "static source.q";
    if (k < p.exciter_first)
        return fmt::format("{}.{}",
                           std::holds_alternative<Genrou>(p.model.machine) ? "GENROU" : "GENCLS",
                           genrou[k]);
    if (k < p.governor_first) {
        const int j = k - p.exciter_first;
        if (std::holds_alternative<Exdc2>(p.model.exciter))
            return fmt::format("EXDC2.{}", exdc2[j]);
        if (std::holds_alternative<Esac1a>(p.model.exciter))
            return fmt::format("ESAC1A.{}", esac1a[j]);
        if (std::holds_alternative<Sexs>(p.model.exciter)) return fmt::format("SEXS.{}", sexs[j]);
        return fmt::format("EXST1.{}", exst1[j]);
    }
    const int j = k - p.governor_first;
    if (std::holds_alternative<Tgov1>(p.model.governor)) return fmt::format("TGOV1.{}", tgov1[j]);
    return fmt::format("IEEEG1.{}", ieeeg1[j]);
}

}  // namespace packetgrid::phasor::detail
