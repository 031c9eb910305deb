// Resolution of the sensor-choice CLI options against the catalog.
#include "cli/sensor_options.hpp"

#include "cli/flag_checks.hpp"

#include <sstream>
#include <stdexcept>

namespace terraloc::cli {

void fail(const std::string& msg) { throw std::runtime_error(msg); }

std::vector<std::string> split_list(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ','))
    if (!item.empty()) out.push_back(item);
  return out;
}

void SensorChoice::add_to(CLI::App& cmd, bool with_default_sensor) {
  auto* s = cmd.add_option("--sensor", sensor,
                           "Sensor profile from the catalog (" + SensorCatalog::builtin().names() + ")");
  if (with_default_sensor) s->capture_default_str();
  cmd.add_option("--catalog", catalog_file, "Extra sensor catalog JSON (adds/overrides profiles)")
      ->check(CLI::ExistingFile);
  // The bounds of GyroNoiseParams::IsValid, checked here to name the flag.
  cmd.add_option("--N", N, "Angle random walk N [deg/sqrt(s)] (overrides the profile)")->check(finite_in(0.0, 10.0));
  cmd.add_option("--B", B, "Bias instability: Gauss-Markov stationary std B [deg/s]")->check(finite_in(0.0, 100.0));
  cmd.add_option("--Tc", Tc, "Gauss-Markov correlation time Tc [s]")->check(finite_positive(1e8));
  cmd.add_option("--K", K, "Rate random walk K [deg/s/sqrt(s)] (default 0)")->check(finite_in(0.0, 10.0));
  cmd.add_option("--quantum", quantum, "Angle quantization step [deg] (default 0: off)")->check(finite_in(0.0, 10.0));
}

SensorCatalog SensorChoice::catalog() const {
  SensorCatalog cat = SensorCatalog::builtin();
  if (!catalog_file.empty()) {
    auto extra = SensorCatalog::load_file(catalog_file);
    if (!extra) fail(extra.error());
    cat.merge(*extra);
  }
  return cat;
}

SensorProfile SensorChoice::resolve() const {
  SensorProfile p;
  if (!sensor.empty()) {
    const SensorCatalog cat = catalog();
    const SensorProfile* found = cat.find(sensor);
    if (found == nullptr) fail("unknown sensor '" + sensor + "'; known: " + cat.names());
    p = *found;
  } else {
    if (N < 0 || B < 0) fail("give --sensor NAME, or both --N and --B (and optionally --Tc)");
    p.name = "custom";
    p.grade = "custom";
    p.gyro.Tc_s = 200.0;
  }
  if (N >= 0) p.gyro.N_deg_per_sqrt_s = N;
  if (B >= 0) p.gyro.B_deg_per_s = B;
  if (Tc >= 0) p.gyro.Tc_s = Tc;
  if (K >= 0) p.gyro.K_deg_per_s_sqrt_s = K;
  p.gyro.angle_quantum_deg = quantum;
  if (const Status st = p.gyro.IsValid(); !st) fail("invalid sensor parameters: " + st.error());
  return p;
}

}  // namespace terraloc::cli
