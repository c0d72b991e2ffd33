// SPDX-License-Identifier: MIT
#pragma once
// Options that several subcommands share, declared once so that they read and check alike.

#include <fmt/format.h>

#include <CLI/CLI.hpp>
#include <string>

#include "packetgrid/core/speed.hpp"

/// `--speed S`: a multiple of real time in (0, 1e4], the one rule of every command (a bad
/// value is refused, never coerced).
inline CLI::Option* add_speed_option(CLI::App& app, double& speed, const std::string& help) {
    return app.add_option("--speed", speed, help)
        ->check(CLI::Validator(
            [](std::string& text) -> std::string {
                double s = 0.0;
                try {
                    std::size_t used = 0;
                    s = std::stod(text, &used);
                    if (used != text.size()) return "--speed must be a number";
                } catch (const std::exception&) {
                    return "--speed must be a number";
                }
                if (packetgrid::core::is_valid_speed(s)) return "";
                return fmt::format("--speed {} violates 0 < speed <= {} (a multiple of real time)",
                                   text, packetgrid::core::kMaxSpeed);
            },
            "SPEED"));
}
