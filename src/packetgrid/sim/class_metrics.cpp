// SPDX-License-Identifier: MIT
#include "packetgrid/sim/class_metrics.hpp"

#include <cmath>

namespace packetgrid::sim {

DeviceClassMetrics::DeviceClassMetrics(const pem::ClassBreakdown& fleet)
    : sessions_start_(fleet.ev_sessions), sessions_now_(fleet.ev_sessions) {
    for (int k = 0; k < pem::kDeviceClasses; ++k) {
        const auto c = static_cast<pem::DeviceClass>(k);
        auto& m = classes_[static_cast<std::size_t>(k)];
        m.devices = fleet.count(c);
        m.p_base_before_mw = fleet.of(c).p_base_mw;
    }
}

bool DeviceClassMetrics::wanted(const pem::ClassBreakdown& fleet) {
    return fleet.count(pem::DeviceClass::kHeatPump) > 0 ||
           fleet.count(pem::DeviceClass::kEvCharger) > 0;
}

void DeviceClassMetrics::add(const pem::ClassBreakdown& fleet) {
    ++periods_;
    for (int k = 0; k < pem::kDeviceClasses; ++k) {
        const pem::FleetStepStats& s = fleet.of(static_cast<pem::DeviceClass>(k));
        auto& m = classes_[static_cast<std::size_t>(k)];
        const double regulation_mw = s.p_mw - m.p_base_before_mw;
        m.p_sum_mw += s.p_mw;
        m.base_sum_mw += m.p_base_before_mw;
        m.sq_regulation_mw2 += regulation_mw * regulation_mw;
        m.opted_out_device_periods += static_cast<double>(s.opted_out);
        m.qos_violations += s.qos_violations;
        m.optout_events += s.optout_events;
        m.p_base_before_mw = s.p_base_mw;
    }
    sessions_now_ = fleet.ev_sessions;
}

nlohmann::ordered_json DeviceClassMetrics::to_json() const {
    nlohmann::ordered_json j = nlohmann::ordered_json::object();
    const double n = static_cast<double>(std::max<std::int64_t>(periods_, 1));
    for (int k = 0; k < pem::kDeviceClasses; ++k) {
        const auto& m = classes_[static_cast<std::size_t>(k)];
        if (m.devices == 0) continue;
        const auto c = static_cast<pem::DeviceClass>(k);
        auto& o = j[pem::to_string(c)];
        o["devices"] = m.devices;
        o["p_mean_mw"] = m.p_sum_mw / n;
        o["p_baseline_mean_mw"] = m.base_sum_mw / n;
        o["regulation_rms_mw"] = std::sqrt(m.sq_regulation_mw2 / n);
        o["qos_violations"] = m.qos_violations;
        o["optout_events"] = m.optout_events;
        o["optout_fraction"] = m.opted_out_device_periods / (n * static_cast<double>(m.devices));
        if (c == pem::DeviceClass::kEvCharger) {
            const std::int64_t ended = sessions_now_.ended - sessions_start_.ended;
            const std::int64_t on_time = sessions_now_.on_time - sessions_start_.on_time;
            o["sessions_ended"] = ended;
            o["sessions_on_time"] = on_time;
            o["on_time_fraction"] = ended > 0
                                        ? nlohmann::ordered_json(static_cast<double>(on_time) /
                                                                 static_cast<double>(ended))
                                        : nlohmann::ordered_json(nullptr);
        }
    }
    return j;
}

}  // namespace packetgrid::sim
