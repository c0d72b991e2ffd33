// SPDX-License-Identifier: MIT
#pragma once

// What every device class's step loop shares (internal to the fleet).

#include <cmath>
#include <cstdint>
#include <vector>

#include "packetgrid/pem/pem_policy.hpp"
#include "packetgrid/pem/step_sums.hpp"

namespace packetgrid::pem {

struct PacketRequest;

namespace detail {

/// The fleet-wide inputs of one device step.
struct StepContext {
    std::uint64_t seed = 0;
    std::uint64_t step = 0;  ///< steps since the start of the fleet's clock
    double dt_s = 0.0;
    double clock_s = 0.0;  ///< the fleet's clock at the step's start
    int packet_steps = 1;
    int lockout_steps = 0;  ///< the PEM options' off time after a packet or an opt-out
    double mttr_s = 0.0;
    double margin = 0.0;          ///< re-entry hysteresis, fraction of the band
    double outdoor_c = 0.0;       ///< outdoor temperature over this step
    double outdoor_next_c = 0.0;  ///< and over the next (the baseline forecast's)
};

/// Where a water heater's or a battery's terms are written: its record, or the block's sums
/// (the same field names). Recording, the terms go to the record first and are rounded into
/// the sums at the device's end; else each is rounded as it is added. Each field gets at
/// most one term per device, so both round the same numbers.
template <bool kRecord>
auto& term_sink(StepTerms& record, StepSums& sums) {
    if constexpr (kRecord)
        return record;
    else
        return sums;
}

inline bool is_on(Mode m) {
    return m == Mode::kCharge || m == Mode::kOptOutOn;
}

/// Fraction of time a device at state z would run charge packets if every one of its
/// charge requests (hazard mu) were granted: a renewal cycle of a mean wait 1/mu and a
/// packet of length delta gives delta mu / (1 + delta mu) (docs/pem.md).
inline double renewal_on_fraction(double z, double mu, double packet_s) {
    if (z <= 0.0) return 1.0;
    if (z >= 1.0) return 0.0;
    const double dm = packet_s * mu;
    return dm / (1.0 + dm);
}

/// The same for a device that must stay off `off_s` after each packet (a compressor's
/// minimum off time): a cycle of packet, off time and wait gives delta mu / (1 + (delta +
/// off) mu), at most delta / (delta + off) however fast it requests.
inline double renewal_on_fraction(double z, double mu, double packet_s, double off_s) {
    if (z <= 0.0) return 1.0;
    if (z >= 1.0) return 0.0;
    if (std::isinf(mu)) return packet_s / (packet_s + off_s);
    const double dm = packet_s * mu;
    return dm / (1.0 + (packet_s + off_s) * mu);
}

/// The flexibility terms of a device forced on by its opt-out (power pw, W): it is on, and
/// both limits hold it there.
inline void forced_on_terms(StepTerms& t, double pw) {
    t.p_max_w = pw;
    t.p_min_w = pw;
    t.p_on_w = pw;
    t.devices_on = 1;
    t.opted_out = 1;
}

/// The terms of a device running a charge packet: on, and expiring at 1/packet_s.
inline void charge_packet_terms(StepTerms& t, double pw, double packet_s) {
    t.p_on_w = pw;
    t.devices_on = 1;
    t.ramp_down_w_per_s = pw / packet_s;
}

/// The request draw of an idle device (docs/pem.md, "Request hazard"), integrated-hazard
/// form: the hazard mu over the step is taken from the device's budget, and once the budget
/// is spent the device requests a packet of `power_kw` and draws its next Exp(1) budget.
void draw_request(float& budget,
                  double mu,
                  std::uint32_t device,
                  float power_kw,
                  const StepContext& ctx,
                  std::vector<PacketRequest>& out);

}  // namespace detail
}  // namespace packetgrid::pem
