// SPDX-License-Identifier: MIT
#pragma once
// Waiting for a state instead of for a time: a test polls what it can observe (a server's
// /api/state, a log line, a file) until it holds, with a deadline that only bounds a hang.

#include <functional>

namespace packetgrid::testing {

/// How long a test waits for a state before it calls the wait a hang. Generous on purpose:
/// a pass never waits for it, and a machine busy with other work must not fail a test.
inline constexpr double kHangDeadlineS = 120.0;

/// Calls `ready` every `every_ms` until it returns true (then true) or `deadline_s` has
/// passed (then false, after one last call).
bool eventually(const std::function<bool()>& ready,
                double deadline_s = kHangDeadlineS,
                int every_ms = 20);

}  // namespace packetgrid::testing
