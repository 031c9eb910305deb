// Registration functions of the `terraloc` subcommands, one file each.
#pragma once

#include <CLI/CLI.hpp>

namespace terraloc::cli {

void register_imu(CLI::App& app);
void register_track(CLI::App& app);
void register_study(CLI::App& app);
void register_allan(CLI::App& app);
void register_map(CLI::App& app);
void register_sim(CLI::App& app);     // needs a running terraloc-server
void register_replay(CLI::App& app);
void register_load(CLI::App& app);     // needs a running terraloc-server
void register_ctl(CLI::App& app);      // operator commands (DDS + HTTP)

}  // namespace terraloc::cli
