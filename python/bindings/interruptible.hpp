// SPDX-License-Identifier: MIT
#pragma once

// Long C++ work (a run, a fleet's burn-in) done off the GIL and still stopped by Ctrl-C.

#include <pybind11/pybind11.h>

#include <atomic>
#include <functional>

namespace packetgrid::python {

/// Runs `work(stop)` on a thread of its own while the calling thread (holding the GIL)
/// waits without it and looks every 50 ms for a signal and for `stop_requested()` (if
/// given): either sets `stop`, which the work must honour. A signal's exception
/// (KeyboardInterrupt for Ctrl-C) is raised once the work has ended; otherwise the work's
/// own exception, if any. PyErr_CheckSignals does nothing on a thread other than the main
/// one, so called from a worker thread it just waits.
void run_interruptibly(const std::function<void(const std::atomic<bool>& stop)>& work,
                       const std::function<bool()>& stop_requested = {});

}  // namespace packetgrid::python
