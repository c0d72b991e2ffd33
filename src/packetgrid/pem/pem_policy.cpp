// SPDX-License-Identifier: MIT
#include "packetgrid/pem/pem_policy.hpp"

#include "packetgrid/core/options.hpp"

namespace packetgrid::pem {

bool PemOptions::is_valid(std::string* why) const {
    PG_CHECK_OPTION(why, packet_s, packet_s > 0.0 && packet_s <= 86400.0);
    PG_CHECK_OPTION(why, mttr_s, mttr_s >= 0.0 && mttr_s <= 1e6);
    PG_CHECK_OPTION(why, reentry_margin, reentry_margin >= 0.0 && reentry_margin < 0.5);
    PG_CHECK_OPTION(why, lockout_s, lockout_s >= 0.0 && lockout_s <= 86400.0);
    return true;
}

}  // namespace packetgrid::pem
