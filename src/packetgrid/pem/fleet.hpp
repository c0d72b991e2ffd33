// SPDX-License-Identifier: MIT
#pragma once

// Sign convention: fleet power is consumption-positive (W into the fleet > 0). A charge
// request asks for +p, a battery's discharge request for -p.

#include <algorithm>
#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "packetgrid/core/fields.hpp"
#include "packetgrid/core/thread_pool.hpp"
#include "packetgrid/pem/battery.hpp"
#include "packetgrid/pem/draw_profile.hpp"
#include "packetgrid/pem/ev_charger.hpp"
#include "packetgrid/pem/heat_pump.hpp"
#include "packetgrid/pem/pem_policy.hpp"
#include "packetgrid/pem/step_sums.hpp"
#include "packetgrid/pem/water_heater.hpp"

namespace packetgrid::pem {

/// One packet request from an OFF device, in the order the fleet emits them (by device).
struct PacketRequest {
    std::uint32_t device = 0;  ///< fleet-wide device index
    float power_kw = 0.0f;     ///< signed change in fleet power if granted
};

/// The kinds of device a fleet holds, in the order it numbers them.
enum class DeviceClass : std::uint8_t { kWaterHeater, kBattery, kHeatPump, kEvCharger };
inline constexpr int kDeviceClasses = 4;
inline constexpr std::pair<DeviceClass, const char*> kDeviceClassNames[] = {
    {DeviceClass::kWaterHeater, "water_heater"},
    {DeviceClass::kBattery, "battery"},
    {DeviceClass::kHeatPump, "heat_pump"},
    {DeviceClass::kEvCharger, "ev_charger"},
};
const char* to_string(DeviceClass c);

/// The 24 hourly outdoor temperatures of the default day, deg F: a cold winter day, 26 F
/// before dawn to 42 F mid-afternoon.
std::vector<double> default_outdoor_temp_f();

struct FleetOptions {
    /// Device groups; the fleet numbers water heaters first, then batteries, heat pumps and
    /// EV chargers, each kind in group order.
    std::vector<WaterHeaterOptions> water_heaters;
    std::vector<BatteryOptions> batteries;
    std::vector<HeatPumpOptions> heat_pumps;
    std::vector<EvChargerOptions> ev_chargers;
    PemOptions pem;
    /// Device step (request and decision period), seconds; a whole number of microseconds.
    double device_step_s = 2.0;
    /// Hours simulated uncoordinated (every request granted) before t = 0, so that tanks and
    /// batteries start desynchronized, spread the way an uncoordinated fleet spreads itself.
    /// The fleet's clock starts this long before t = 0; FleetVpp::burn_in runs it.
    double burn_in_h = 12.0;
    /// Time of day at t = 0, hours in [0, 24): where the hot-water profile starts.
    double start_hour = 6.0;
    /// The 24 hourly multipliers of hot-water use (see DrawProfile).
    std::vector<double> draw_profile = DrawProfile::default_hourly();
    /// Outdoor temperature at each hour of the day, deg F (24 values, hour 0 first), linear
    /// in between and held over each device step at its midpoint: what the heat pumps'
    /// houses lose heat to (or gain it from).
    std::vector<double> outdoor_temp_f = default_outdoor_temp_f();

    std::int64_t device_count() const;
    /// Device steps from the start of the clock to t = 0: the burn-in's length. The VPP
    /// server counts its decisions from it, so its random draws line up with the fleet's.
    std::int64_t burn_in_steps() const;
    /// The step a lockstep server's decisions start from: the devices report the last two
    /// steps of their burn-in before the run starts (the server's first report needs the
    /// baseline of the step before it), so its step 0 is the burn-in's next-to-last.
    std::int64_t lockstep_first_step() const { return burn_in_steps() - 1; }

    /// The keys of a fleet VPP's table that belong to the fleet (the device groups and the
    /// PEM options are tables of their own; the step and start hour are the scenario's).
    template <class V>
    void visit(V& v) {
        v("burn_in_h", burn_in_h,
          {"h", "simulated before t = 0 so the fleet starts desynchronized"});
        v("draw_profile", draw_profile, {"", "24 hourly hot-water multipliers"});
        v("outdoor_temp_f", outdoor_temp_f, {"F", "24 hourly outdoor temperatures"});
        PG_RULE(v, burn_in_h, burn_in_h >= 0.0 && burn_in_h <= 240.0);
        v.rule("draw_profile", draw_profile, DrawProfile::is_valid_hourly(draw_profile),
               "24 hourly values >= 0 with a positive sum");
        v.rule("outdoor_temp_f", outdoor_temp_f,
               outdoor_temp_f.size() == 24 &&
                   std::all_of(outdoor_temp_f.begin(), outdoor_temp_f.end(),
                               [](double f) { return f >= -60.0 && f <= 130.0; }),
               "24 hourly values in [-60, 130] F");
    }
    /// The field list's rules, then those that tie the fleet to its step and devices.
    bool is_valid(core::Refusal* why = nullptr) const;
};

/// What one device step produced: power over the step just simulated and the fleet's state
/// at its end. Powers in MW (consumption-positive), energies in MWh.
struct FleetStepStats {
    double p_mw = 0.0;            ///< mean fleet power over the step just simulated
    double p_base_mw = 0.0;       ///< expected uncoordinated power over the next step
    double e_mwh = 0.0;           ///< energy state S above the band floors
    double e_capacity_mwh = 0.0;  ///< S at every band ceiling
    double p_on_mw = 0.0;         ///< power of devices on at the step's end (next step's start)
    /// Charge power the fleet can sustain now: forced devices plus, for the others, the power
    /// they would draw if every charge request were granted (renewal estimate, docs/pem.md).
    double p_max_mw = 0.0;
    /// The same in the other direction: forced devices only, storage discharging at the rate
    /// its discharge requests allow.
    double p_min_mw = 0.0;
    double ramp_up_mw_per_s = 0.0;    ///< expected charge-request arrivals x power
    double ramp_down_mw_per_s = 0.0;  ///< packet expiries + discharge-request arrivals
    std::int64_t requests = 0;        ///< requests emitted at the step's end
    std::int64_t devices_on = 0;
    std::int64_t opted_out = 0;      ///< devices in an opt-out state at the step's end
    std::int64_t optout_events = 0;  ///< QoS exits during the step (packets cut short included)
    std::int64_t expiries = 0;       ///< packets that ran to their end during the step
    /// Device-steps ending beyond the band by more than one step's largest drift while the
    /// device's power pushed the wrong way (a physical check of the opt-out, docs/pem.md).
    std::int64_t qos_violations = 0;
    /// Device-steps ending below the band by more than one step's drift with the element on:
    /// hot-water draws beyond the tank's recovery, which no controller can prevent.
    std::int64_t draw_excursions = 0;
};

/// Cumulative energy flows, MWh, for the energy-balance check:
/// grid_in = delta S + standby_loss + draws + conversion_loss.
struct EnergyLedger {
    double grid_in_mwh = 0.0;
    double standby_loss_mwh = 0.0;
    double draw_mwh = 0.0;
    double conversion_loss_mwh = 0.0;
};

/// What a device says of itself when it registers (the network emulator's hello); its
/// reports of each step are its StepTerms record.
struct DeviceReading {
    DeviceClass device_class = DeviceClass::kWaterHeater;
    double rating_kw = 0.0;  ///< packet power
};

/// Charging sessions of a fleet's EV chargers that have ended (the car left), and how many of
/// them had all their energy by then.
struct EvSessionTally {
    std::int64_t ended = 0, on_time = 0;
    void add(const EvSessionTally& o) {
        ended += o.ended;
        on_time += o.on_time;
    }
};

/// A fleet's figures by kind of device for the step it has just simulated: its devices of
/// each kind and their step statistics (the fleet's are their sum), and its EV charging
/// sessions so far.
struct ClassBreakdown {
    std::array<std::int64_t, kDeviceClasses> devices{};
    std::array<FleetStepStats, kDeviceClasses> stats{};
    EvSessionTally ev_sessions;
    std::int64_t count(DeviceClass c) const { return devices[static_cast<std::size_t>(c)]; }
    const FleetStepStats& of(DeviceClass c) const { return stats[static_cast<std::size_t>(c)]; }
};

/// A fleet of packetized water heaters, batteries, heat pumps and EV chargers: the water
/// heaters and batteries as structures of arrays (the hot loops), the others as arrays of
/// records.
///
/// Stepping is data-parallel over blocks of devices; the sums are integers (StepSums) and
/// every random draw is keyed by (seed, device, step), so the results are bit-identical for
/// any thread count or split of the devices.
class Fleet {
  public:
    /// Validates the options (throws core::ConfigError) and draws each device's parameters
    /// and initial state. `pool` may be null (single thread) and must outlive the fleet.
    Fleet(const FleetOptions& options, std::uint64_t seed, core::ThreadPool* pool);
    ~Fleet();
    Fleet(Fleet&&) noexcept;
    Fleet& operator=(Fleet&&) noexcept;

    /// Advances one device step with the current modes: draws, tank and cell physics, packet
    /// timers, opt-out checks, then the requests of the OFF devices at the step's end.
    const FleetStepStats& advance();

    /// The requests emitted by the last advance(), ordered by device index.
    std::span<const PacketRequest> requests() const;
    /// Starts a packet for each request i with granted[i] != 0; granted has the size of
    /// requests(). Call once per advance(), before the next advance().
    void apply_grants(std::span<const std::uint8_t> granted);

    std::int64_t size() const;
    std::int64_t water_heater_count() const;
    /// Devices of one class, and the fleet index of its first.
    std::int64_t class_count(DeviceClass c) const;
    std::int64_t class_first_device(DeviceClass c) const;
    /// The step statistics of one class's devices alone (the fleet's are their sum).
    const FleetStepStats& class_stats(DeviceClass c) const;
    /// EV charging sessions ended so far, burn-in included.
    const EvSessionTally& ev_sessions() const;
    /// An EV charger's session: the one plugged in, else the next (clock seconds).
    const EvSession& ev_session(std::int64_t device) const;
    /// Whether an EV charger has a car plugged in.
    bool ev_plugged(std::int64_t device) const;
    /// Seconds since t = 0 at the end of the last step (negative during burn-in).
    double time_s() const;
    double device_step_s() const;
    /// Device steps from the start of the clock to t = 0.
    std::int64_t burn_in_steps() const;
    /// Device steps simulated so far, burn-in included.
    std::int64_t steps_done() const;
    int packet_steps() const;
    const FleetStepStats& last_stats() const;
    const EnergyLedger& energy() const;

    /// Keeps each device's own terms of the step sums (its StepTerms record) from the next
    /// advance() on, for the network emulator's status reports; the fleet's results do not
    /// change.
    void record_devices(bool on);
    /// Per device, the terms of the last advance() (empty unless recording).
    std::span<const StepTerms> device_records() const;
    /// A device's stored energy at its band ceiling, J (the fleet's capacity sums it).
    double e_capacity_j(std::int64_t device) const;
    /// A device's stored energy above its band floor now, J (the fleet's e_mwh sums it).
    double energy_j(std::int64_t device) const;

    Mode mode(std::int64_t device) const;
    /// Normalized state z (0 at the band floor, 1 at the ceiling) of one device.
    double z(std::int64_t device) const;
    DeviceReading device(std::int64_t device) const;
    /// Tank temperature (water heaters) or indoor air temperature (heat pumps), deg F; NaN
    /// for the other classes.
    double temperature_f(std::int64_t device) const;

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace packetgrid::pem
