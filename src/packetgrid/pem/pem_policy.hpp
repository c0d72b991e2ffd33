// SPDX-License-Identifier: MIT
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

#include "packetgrid/core/fields.hpp"

namespace packetgrid::pem {

/// The logical state of a packetized device (paper Sec. II, with the opt-out split by
/// direction, docs/pem.md "Opt-out and re-entry").
enum class Mode : std::uint8_t {
    kOff = 0,        ///< idle; requests packets at random
    kCharge = 1,     ///< running a granted charge packet (water heater: element on)
    kDischarge = 2,  ///< running a granted discharge packet (storage only)
    kOptOutOn = 3,   ///< below its band: charging without permission until re-entry
    kOptOutOff = 4,  ///< above its band: idle without requesting until re-entry
};

/// Options of the PEM device policy shared by every device of a fleet.
struct PemOptions {
    /// Length of a charge or discharge packet, seconds. A multiple of the device step. The
    /// packet runs to its end unless the device's own QoS limit cuts it short.
    double packet_s = 180.0;
    /// Mean time to request (MTTR) at the set-point, seconds: 1/mu(z_set). 0 means "equal to
    /// packet_s", the convention of the public PEM code (docs/pem.md, "Packets and MTTR").
    double mttr_s = 0.0;
    /// Re-entry hysteresis, as a fraction of the band: a device forced on below its band
    /// returns to PEM once z >= reentry_margin, one forced off above once
    /// z <= 1 - reentry_margin. 0 re-enters at the band edge.
    double reentry_margin = 0.1;
    /// Time a device stays off without requesting after a packet or a QoS exit, seconds
    /// (compressor-style lockout). 0 disables it. A multiple of the device step.
    double lockout_s = 0.0;

    double effective_mttr_s() const { return mttr_s > 0.0 ? mttr_s : packet_s; }

    template <class V>
    void visit(V& v) {
        v("packet_s", packet_s, {"s", "packet length, a multiple of the device step"});
        v("mttr_s", mttr_s, {"s", "mean time to request at the set-point (0: packet_s)"});
        v("reentry_margin", reentry_margin, {"", "re-entry hysteresis, fraction of the band"});
        v("lockout_s", lockout_s, {"s", "off time after a packet or a QoS exit"});
        PG_RULE(v, packet_s, packet_s > 0.0 && packet_s <= 86400.0);
        // Its inverse is a hazard rate: a subnormal mttr_s would make it infinite.
        PG_RULE(v, mttr_s, mttr_s == 0.0 || (mttr_s >= 1e-3 && mttr_s <= 1e6));
        PG_RULE(v, reentry_margin, reentry_margin >= 0.0 && reentry_margin < 0.5);
        PG_RULE(v, lockout_s, lockout_s >= 0.0 && lockout_s <= 86400.0);
    }
    bool is_valid(core::Refusal* why = nullptr) const { return core::check_rules(*this, why); }
};

/// Charge-request hazard mu_c(z) in 1/s (docs/pem.md, "Request hazard"):
/// mu(z) = (1/M) (1 - z)/z * z_set/(1 - z_set); infinite at z <= 0, zero at z >= 1.
inline double charge_hazard_per_s(double z, double z_set, double mttr_s) {
    if (z <= 0.0) return std::numeric_limits<double>::infinity();
    if (z >= 1.0) return 0.0;
    return (1.0 - z) / z * (z_set / (1.0 - z_set)) / mttr_s;
}

/// Discharge-request hazard mu_d(z) in 1/s, the mirror of the charge law: a full battery
/// offers discharge eagerly, an empty one never does.
inline double discharge_hazard_per_s(double z, double z_set, double mttr_s) {
    return charge_hazard_per_s(1.0 - z, 1.0 - z_set, mttr_s);
}

/// Probability that an OFF device requests within one step of dt_s at fixed z.
inline double request_probability(double hazard_per_s, double dt_s) {
    return -std::expm1(-hazard_per_s * dt_s);
}

}  // namespace packetgrid::pem
