// Reading and writing the files of a study directory.
#include "cli/study_io.hpp"

#include <cmath>
#include <filesystem>
#include <fmt/format.h>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "cli/sensor_options.hpp"
#include "io/text_file.hpp"

namespace terraloc::cli {
namespace {
/// A study.json of a large grid is ~100 kB.
constexpr std::uintmax_t kMaxStudyJsonBytes = 64 * io::kMiB;
}  // namespace

void write_study_json(const std::string& dir, const StudyPlan& plan, const std::string& map_name) {
  const auto& o = plan.options;
  nlohmann::json j;
  j["format"] = "terraloc-study";
  j["version"] = 1;
  j["fingerprint"] = plan.fingerprint();
  j["map"] = map_name;
  j["options"] = {{"N_values", o.N_values}, {"B_values", o.B_values}, {"Tc_s", o.Tc_s},
                  {"sensors", o.sensors},   {"repetitions", o.repetitions}, {"drive_s", o.drive_s}, {"stop_probability", o.stop_probability},
                  {"seed", o.seed},         {"mode", std::string(to_string(o.mode))}, {"bias_state", o.bias_state},
                  {"road", std::string(to_string(o.road))}};
  nlohmann::json pts = nlohmann::json::array();
  for (const auto& p : plan.points)
    pts.push_back({{"kind", p.kind}, {"label", p.label}, {"N", p.gyro.N_deg_per_sqrt_s}, {"B", p.gyro.B_deg_per_s},
                   {"Tc", p.gyro.Tc_s}, {"price_usd", p.price_usd}});
  j["points"] = pts;
  std::ofstream f(dir + "/study.json");
  f << j.dump(2) << "\n";
  if (!f) fail("cannot write " + dir + "/study.json");
}

StudyPlan read_study_json(const std::string& dir, std::string* map_name) {
  std::error_code ec;
  if (!std::filesystem::exists(dir + "/study.json", ec))
    fail(dir + ": no study.json (is this a study directory? run `terraloc study run --out " + dir + "`)");
  auto f = io::open_regular_file(dir + "/study.json", kMaxStudyJsonBytes);
  if (!f) fail(f.error());
  nlohmann::json j;
  try {
    *f >> j;
  } catch (const std::exception& e) {
    fail(dir + "/study.json: not valid JSON: " + e.what());
  }
  if (j.value("format", "") != "terraloc-study") fail(dir + "/study.json: not a terraloc study file");
  StudyPlan plan;
  try {
    const auto& o = j.at("options");
    plan.options.N_values = o.at("N_values").get<std::vector<double>>();
    plan.options.B_values = o.at("B_values").get<std::vector<double>>();
    plan.options.Tc_s = o.at("Tc_s").get<double>();
    plan.options.sensors = o.at("sensors").get<std::vector<std::string>>();
    plan.options.repetitions = o.at("repetitions").get<int>();
    plan.options.drive_s = o.at("drive_s").get<double>();
    plan.options.stop_probability = o.value("stop_probability", 0.0);
    plan.options.seed = o.at("seed").get<std::uint64_t>();
    plan.options.mode = parse_attitude_mode(o.at("mode").get<std::string>()).value_or(AttitudeMode::kDirect);
    plan.options.bias_state = o.at("bias_state").get<bool>();
    const auto road = parse_road_mismatch(o.value("road", std::string("iso")));
    if (!road) fail(dir + "/study.json: unknown road '" + o.value("road", std::string()) + "'");
    plan.options.road = *road;
    for (const auto& p : j.at("points")) {
      StudyPoint sp;
      sp.kind = p.at("kind").get<std::string>();
      sp.label = p.at("label").get<std::string>();
      sp.gyro = {p.at("N").get<double>(), p.at("B").get<double>(), p.at("Tc").get<double>(), 0.0, 0.0};
      sp.price_usd = p.at("price_usd").get<double>();
      plan.points.push_back(sp);
    }
    if (map_name != nullptr) *map_name = j.value("map", "builtin");
  } catch (const std::exception& e) {
    fail(dir + "/study.json: " + e.what());
  }
  if (const Status st = plan.options.IsValid(); !st) fail(dir + "/study.json: options: " + st.error());
  for (std::size_t i = 0; i < plan.points.size(); ++i) {
    const StudyPoint& p = plan.points[i];
    if (const Status st = p.gyro.IsValid(); !st) fail(fmt::format("{}/study.json: points[{}]: {}", dir, i, st.error()));
    if (!(std::isfinite(p.price_usd) && p.price_usd >= 0 && p.price_usd <= 1e9))
      fail(fmt::format("{}/study.json: points[{}]: price_usd {} is not in [0, 1e9]", dir, i, p.price_usd));
  }
  return plan;
}

std::string runs_csv_header() {
  return "point,label,repetition,seed,mean_abs_error_m,rms_error_m,error_variance_m2,max_abs_error_m,"
         "final_abs_error_m,pcrb_rms_m,tracking_fraction,distance_m,relocations,complete\n";
}

std::string runs_csv_row(const StudyPlan& plan, const RunRecord& r) {
  // The trailing `complete` column (always 1) marks a row written whole: a
  // row torn by an interrupted write lacks it and is not trusted on resume.
  return fmt::format("{},\"{}\",{},{},{:.6g},{:.6g},{:.6g},{:.6g},{:.6g},{:.6g},{:.4f},{:.1f},{},1\n", r.point,
                     plan.points[r.point].label, r.repetition, plan.run_seed(r.repetition), r.mean_abs_error_m,
                     r.rms_error_m, r.error_variance_m2, r.max_abs_error_m, r.final_abs_error_m, r.pcrb_rms_m,
                     r.tracking_fraction, r.distance_m, r.relocations);
}

std::vector<RunRecord> read_runs_csv(const std::string& dir, const StudyPlan& plan) {
  std::vector<RunRecord> out;
  const std::string path = dir + "/runs.csv";
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return out;
  auto f = io::open_regular_file(path, io::kGiB);
  if (!f) fail(f.error());
  io::LineReader lr(*f);
  std::string_view text;
  std::size_t row = 0;
  while (lr.next(&text)) {
    row = lr.line_number();
    const std::string line(text);
    if (row == 1 || line.empty()) continue;
    // The label is quoted and may hold commas: split around it.
    const auto q1 = line.find('"'), q2 = line.find('"', q1 + 1);
    if (q1 == std::string::npos || q2 == std::string::npos || q2 + 2 > line.size()) {
      // A partial last line from an interrupted run: ignore it.
      continue;
    }
    std::vector<std::string> a;
    std::stringstream head(line.substr(0, q1)), tail(line.substr(q2 + 2));
    std::string cell;
    while (std::getline(head, cell, ',')) a.push_back(cell);
    std::vector<std::string> b;
    while (std::getline(tail, cell, ',')) b.push_back(cell);
    if (a.size() != 1 || b.size() != 12 || b[11] != "1") continue;  // torn or truncated row
    try {
      RunRecord r;
      r.point = std::stoul(a[0]);
      r.repetition = std::stoi(b[0]);
      r.mean_abs_error_m = std::stod(b[2]);
      r.rms_error_m = std::stod(b[3]);
      r.error_variance_m2 = std::stod(b[4]);
      r.max_abs_error_m = std::stod(b[5]);
      r.final_abs_error_m = std::stod(b[6]);
      r.pcrb_rms_m = std::stod(b[7]);
      r.tracking_fraction = std::stod(b[8]);
      r.distance_m = std::stod(b[9]);
      r.relocations = std::stoi(b[10]);
      if (a[0].empty() || a[0].front() == '-' || r.point >= plan.points.size())
        fail(fmt::format("{}/runs.csv row {}: point {} is not in study.json", dir, row, io::quote_value(a[0])));
      if (r.repetition < 0 || r.repetition >= plan.options.repetitions)
        fail(fmt::format("{}/runs.csv row {}: repetition {} is not in [0, {})", dir, row, r.repetition,
                         plan.options.repetitions));
      for (double v : {r.mean_abs_error_m, r.rms_error_m, r.error_variance_m2, r.max_abs_error_m,
                       r.final_abs_error_m, r.pcrb_rms_m, r.distance_m})
        if (!(v >= 0 && std::isfinite(v))) fail(fmt::format("{}/runs.csv row {}: {} is not a finite number >= 0", dir, row, v));
      if (!(r.tracking_fraction >= 0 && r.tracking_fraction <= 1))
        fail(fmt::format("{}/runs.csv row {}: tracking_fraction {} is not in [0, 1]", dir, row, r.tracking_fraction));
      if (r.relocations < 0) fail(fmt::format("{}/runs.csv row {}: relocations {} < 0", dir, row, r.relocations));
      out.push_back(r);
    } catch (const std::invalid_argument&) {
      fail(fmt::format("{}/runs.csv row {}: not a number", dir, row));
    } catch (const std::out_of_range&) {
      fail(fmt::format("{}/runs.csv row {}: a number out of range", dir, row));
    }
  }
  if (lr.failed()) fail(path + ": " + lr.error());
  return out;
}

}  // namespace terraloc::cli
