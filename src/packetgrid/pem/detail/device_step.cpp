// SPDX-License-Identifier: MIT
#include "packetgrid/pem/detail/device_step.hpp"

#include "packetgrid/core/rng.hpp"
#include "packetgrid/pem/fleet.hpp"

namespace packetgrid::pem::detail {

void draw_request(float& budget,
                  double mu,
                  std::uint32_t device,
                  float power_kw,
                  const StepContext& ctx,
                  std::vector<PacketRequest>& out) {
    budget -= static_cast<float>(mu * ctx.dt_s);
    if (budget > 0.0f) return;
    out.push_back({device, power_kw});
    core::RandomStream rng(ctx.seed, device, ctx.step, core::RngPurpose::kRequest);
    budget = static_cast<float>(rng.exponential());
}

}  // namespace packetgrid::pem::detail
