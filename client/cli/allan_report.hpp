// Presentation of an Allan characterization shared by the CLI commands.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "allan/noise_estimate.hpp"

namespace terraloc::cli {

const char* kind_name(allan::BiasKind k);
/// Log-log ADEV with CIs, the fitted ±½ lines, the flat line and read points.
void write_allan_plot(const std::string& out, const allan::NoiseEstimate& e);
/// The documented JSON fields (N_deg_per_sqrt_s, B_deg_per_s, ..., taus, adev).
nlohmann::json allan_json(const allan::NoiseEstimate& e);
/// The aligned human table of N, B, K, Tc with intervals and read points.
void print_allan_table(const allan::NoiseEstimate& e);

}  // namespace terraloc::cli
