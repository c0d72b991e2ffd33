// SPDX-License-Identifier: MIT
#include "packetgrid/pem/battery.hpp"

#include "packetgrid/core/options.hpp"

namespace packetgrid::pem {

bool BatteryOptions::is_valid(std::string* why) const {
    PG_CHECK_OPTION(why, count, count > 0 && count <= 100000000);
    PG_CHECK_OPTION(why, power_kw, power_kw > 0.0 && power_kw <= 1000.0);
    PG_CHECK_OPTION(why, capacity_kwh, capacity_kwh > 0.0 && capacity_kwh <= 10000.0);
    PG_CHECK_OPTION(why, eta_ch, eta_ch > 0.0 && eta_ch <= 1.0);
    PG_CHECK_OPTION(why, eta_dis, eta_dis > 0.0 && eta_dis <= 1.0);
    PG_CHECK_OPTION(why, soc_min, soc_min >= 0.0 && soc_min < 1.0);
    PG_CHECK_OPTION(why, soc_max, soc_max > soc_min && soc_max <= 1.0);
    PG_CHECK_OPTION(why, soc_set, soc_set > soc_min && soc_set < soc_max);
    return true;
}

}  // namespace packetgrid::pem
