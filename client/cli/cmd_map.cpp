// `terraloc map`: synthesise, import, describe and export terrain attitude maps.
#include <cmath>
#include <cstdio>
#include <fmt/format.h>
#include <memory>
#include <nlohmann/json.hpp>

#include "cli/commands.hpp"
#include "cli/flag_checks.hpp"
#include "cli/map_source.hpp"
#include "cli/sensor_options.hpp"
#include "map/map_store.hpp"
#include "map/survey_import.hpp"
#include "map/synth_network.hpp"

namespace terraloc::cli {
namespace {

struct SynthArgs {
  std::string network = "grid";
  double length_m = 2000.0;
  int rows = 3, cols = 3;
  double block_m = 300.0;
  std::string roughness = "B";
  double spacing_m = 0.5;
  std::uint64_t seed = 1;
  bool roll = false, two_way = false, json = false;
  std::string out;
};

void print_saved(const AttitudeMap& m, const std::string& out, std::uintmax_t bytes, bool json,
                 nlohmann::json extra = nlohmann::json::object()) {
  if (json) {
    extra["out"] = out;
    extra["file_bytes"] = bytes;
    extra["nodes"] = m.node_count();
    extra["segments"] = m.segment_count();
    extra["total_length_m"] = m.total_length_m();
    std::puts(extra.dump(2).c_str());
  } else {
    fmt::print("wrote {} ({} nodes, {} segments, {:.3f} km, {} bytes)\n", out, m.node_count(),
               m.segment_count(), m.total_length_m() / 1000.0, bytes);
  }
}

void run_synth(const SynthArgs& a) {
  NetworkOptions o;
  const auto kind = parse_network_kind(a.network);
  if (!kind) fail("--network must be loop, grid or random");
  const auto cls = parse_roughness_class(a.roughness);
  if (!cls) fail("--roughness must be one of A, B, C, D, E (ISO 8608 class)");
  o.kind = *kind;
  o.loop_length_m = a.length_m;
  o.loop_two_way = a.two_way;
  o.random_total_length_m = a.length_m;
  o.rows = a.rows;
  o.cols = a.cols;
  o.block_m = a.block_m;
  o.profile.roughness.road_class = *cls;
  o.profile.spacing_m = a.spacing_m;
  o.profile.with_roll = a.roll;
  o.seed = a.seed;
  auto m = synth_network(o);
  if (!m) fail(m.error());
  const std::string desc = fmt::format("synth network={} roughness={} spacing={} seed={}", a.network,
                                       a.roughness, a.spacing_m, a.seed);
  auto saved = save_map(*m, a.out, desc);
  if (!saved) fail(saved.error());
  print_saved(*m, a.out, *saved, a.json, {{"description", desc}});
}

struct ImportArgs {
  std::vector<std::string> files;
  SurveyOptions opt;
  std::string out;
  bool json = false;
};

void run_import(const ImportArgs& a) {
  auto r = import_surveys(a.files, a.opt);
  if (!r) fail(r.error());
  auto saved = save_map(r->map, a.out, "survey import");
  if (!saved) fail(saved.error());
  nlohmann::json reports = nlohmann::json::array();
  for (const auto& rep : r->reports) {
    nlohmann::json gaps = nlohmann::json::array();
    for (const auto& g : rep.gaps)
      gaps.push_back({{"row", g.row}, {"t_s", g.t_s}, {"duration_s", g.duration_s}, {"distance_m", g.distance_m}});
    reports.push_back({{"source", rep.source}, {"rows", rep.rows}, {"kept", rep.kept}, {"dropped", rep.dropped},
                       {"dropped_quality", rep.dropped_quality}, {"quality_guarded", rep.quality_guarded},
                       {"length_m", rep.length_m}, {"gap_length_m", rep.gap_length_m}, {"gaps", gaps},
                       {"pitch_measured", rep.pitch_measured}, {"roll_measured", rep.roll_measured},
                       {"elevation_residual_std_m", rep.elevation_residual_std_m}});
  }
  if (!a.json) {
    for (const auto& rep : r->reports) {
      fmt::print("{}: {} rows, {} kept, {} stationary/duplicate dropped, {} failed the quality column{}, {:.1f} m, "
                 "pitch {}\n",
                 rep.source, rep.rows, rep.kept, rep.dropped, rep.dropped_quality,
                 rep.quality_guarded > 0 ? fmt::format(" ({} more next to a failing row kept no attitude)", rep.quality_guarded)
                                         : std::string(),
                 rep.length_m,
                 rep.pitch_measured ? "measured" : "derived from smoothed elevation");
      for (const auto& g : rep.gaps)
        fmt::print("  GPS gap bridged at row {} (t = {:.2f} s): {:.2f} s, {:.1f} m\n", g.row, g.t_s, g.duration_s,
                   g.distance_m);
    }
  }
  const MismatchModel& mm = r->map.mismatch();
  nlohmann::json extra = {{"drives", reports},
                          {"mismatch",
                           {{"offset_std_deg", mm.offset_std_deg},
                            {"offset_length_m", mm.offset_length_m},
                            {"white_std_deg", mm.white_std_deg},
                            {"white_length_m", mm.white_length_m},
                            {"passes", mm.passes}}}};
  if (a.opt.merge_passes) {
    const PassStats& ps = r->passes;
    extra["passes"] = {{"passes", ps.passes},
                       {"pairs", ps.pairs},
                       {"pass_to_pass_rms_deg", ps.pass_to_pass_rms_deg},
                       {"coverage", ps.coverage}};
    if (!a.json)
      fmt::print("{} passes merged: pitch differs by {:.3f}° RMS between two passes ({} pairs), {:.0f} % of the road "
                 "covered by two or more\n",
                 ps.passes, ps.pass_to_pass_rms_deg, ps.pairs, 100.0 * ps.coverage);
  }
  if (!a.json)
    fmt::print("mismatch model stored: offset {:.3f}° over {:.0f} m, rest {:.3f}° over {:.0f} m ({})\n",
               mm.offset_std_deg, mm.offset_length_m, mm.white_std_deg, mm.white_length_m,
               mm.passes > 1 ? "measured between the passes" : "the single-pass survey default");
  print_saved(r->map, a.out, *saved, a.json, extra);
}

nlohmann::json map_info(const AttitudeMap& m) {
  double sum = 0, sum2 = 0, mx = 0;
  std::size_t n = 0, roll_segments = 0;
  for (SegmentId i = 0; i < m.segment_count(); ++i) {
    for (float p : m.pitch_samples(i)) sum += p, sum2 += double(p) * p, mx = std::max(mx, std::fabs(double(p)));
    n += m.pitch_samples(i).size();
    roll_segments += m.has_roll(i) ? 1 : 0;
  }
  const double mean = sum / static_cast<double>(n);
  const double bytes = static_cast<double>(m.memory_bytes());
  return {{"nodes", m.node_count()},
          {"segments", m.segment_count()},
          {"total_length_km", m.total_length_m() / 1000.0},
          {"spacing_m", m.nominal_spacing_m()},
          {"origin", {{"lat_deg", m.origin().lat_deg}, {"lon_deg", m.origin().lon_deg}, {"height_m", m.origin().height_m}}},
          {"memory_bytes", m.memory_bytes()},
          {"bytes_per_m", bytes / m.total_length_m()},
          {"samples", n},
          {"segments_with_roll", roll_segments},
          {"pitch_deg", {{"mean", mean}, {"std", std::sqrt(std::max(0.0, sum2 / static_cast<double>(n) - mean * mean))},
                         {"max_abs", mx}}}};
}

void run_info(const std::string& map_choice, bool json) {
  const AttitudeMap m = resolve_map(map_choice);
  nlohmann::json j = map_info(m);
  // The road model a surveyed map carries, and its per-sample pass-to-pass variance.
  const MismatchModel& mm = m.mismatch();
  double var_sum = 0, var_max = 0;
  std::size_t var_n = 0;
  for (SegmentId i = 0; i < m.segment_count(); ++i)
    for (float v : m.pitch_variance_samples(i)) var_sum += v, var_max = std::max(var_max, double(v)), ++var_n;
  j["mismatch"] = mm.known ? nlohmann::json{{"offset_std_deg", mm.offset_std_deg},
                                            {"offset_length_m", mm.offset_length_m},
                                            {"white_std_deg", mm.white_std_deg},
                                            {"white_length_m", mm.white_length_m},
                                            {"passes", mm.passes}}
                           : nlohmann::json();
  j["pitch_variance"] = var_n > 0 ? nlohmann::json{{"samples", var_n},
                                                   {"rms_std_deg", std::sqrt(var_sum / static_cast<double>(var_n))},
                                                   {"max_std_deg", std::sqrt(var_max)}}
                                  : nlohmann::json();
  if (json) {
    std::puts(j.dump(2).c_str());
    return;
  }
  fmt::print("map:       {}\n", map_choice);
  fmt::print("nodes:     {}\nsegments:  {} ({} with roll)\n", m.node_count(), m.segment_count(),
             j["segments_with_roll"].get<std::size_t>());
  fmt::print("length:    {:.3f} km (directed)\nspacing:   {} m ({} samples)\n", m.total_length_m() / 1000.0,
             m.nominal_spacing_m(), j["samples"].get<std::size_t>());
  fmt::print("origin:    {:.7f}°, {:.7f}°, {:.2f} m\n", m.origin().lat_deg, m.origin().lon_deg, m.origin().height_m);
  fmt::print("memory:    {} bytes ({:.2f} bytes/m)\n", m.memory_bytes(), j["bytes_per_m"].get<double>());
  fmt::print("pitch:     mean {:.3f}°, std {:.3f}°, max |pitch| {:.3f}°\n", j["pitch_deg"]["mean"].get<double>(),
             j["pitch_deg"]["std"].get<double>(), j["pitch_deg"]["max_abs"].get<double>());
  if (mm.known)
    fmt::print("mismatch:  offset {:.3f}° over {:.0f} m + {:.3f}° over {:.0f} m ({}; the tracker's road model)\n",
               mm.offset_std_deg, mm.offset_length_m, mm.white_std_deg, mm.white_length_m,
               mm.passes > 1 ? fmt::format("measured between {} passes", mm.passes) : "single-pass survey default");
  else
    fmt::print("mismatch:  none stored (synthetic road model of the tracker's options)\n");
  if (var_n > 0)
    fmt::print("variance:  pass-to-pass pitch std {:.3f}° RMS over {} samples, max {:.3f}°\n",
               j["pitch_variance"]["rms_std_deg"].get<double>(), var_n, std::sqrt(var_max));
}

struct ExportArgs {
  std::string map = "builtin", format = "csv", out;
  bool json = false;
};

void run_export(const ExportArgs& a) {
  const AttitudeMap m = resolve_map(a.map);
  std::FILE* f = std::fopen(a.out.c_str(), "w");
  if (f == nullptr) fail("cannot write '" + a.out + "'");
  std::size_t rows = 0;
  if (a.format == "csv") {
    std::fputs("segment,start,end,s_m,east_m,north_m,lat_deg,lon_deg,pitch_deg,roll_deg\n", f);
    for (SegmentId i = 0; i < m.segment_count(); ++i) {
      const Segment& seg = m.segment(i);
      const auto p = m.pitch_samples(i);
      const auto r = m.roll_samples(i);
      for (std::size_t k = 0; k < p.size(); ++k, ++rows) {
        const double s = static_cast<double>(k) * seg.spacing_m;
        const auto xy = m.xy(i, s);
        const LatLon ll = m.latlon(i, s);
        fmt::print(f, "{},{},{},{:.3f},{:.3f},{:.3f},{:.8f},{:.8f},{:.5f},{}\n", i, seg.start, seg.end, s, xy.x(),
                   xy.y(), ll.lat_deg, ll.lon_deg, p[k], r.empty() ? std::string() : fmt::format("{:.5f}", r[k]));
      }
    }
  } else if (a.format == "geojson") {
    nlohmann::json features = nlohmann::json::array();
    for (SegmentId i = 0; i < m.segment_count(); ++i) {
      const Segment& seg = m.segment(i);
      nlohmann::json coords = nlohmann::json::array();
      const auto poly = m.polyline(i);
      const double step = seg.length_m / static_cast<double>(std::max<std::size_t>(poly.size() - 1, 1));
      for (std::size_t k = 0; k < poly.size(); ++k) {
        const LatLon ll = m.latlon(i, static_cast<double>(k) * step);
        coords.push_back({ll.lon_deg, ll.lat_deg});
      }
      features.push_back({{"type", "Feature"},
                          {"geometry", {{"type", "LineString"}, {"coordinates", coords}}},
                          {"properties", {{"id", i}, {"start", seg.start}, {"end", seg.end}, {"length_m", seg.length_m},
                                          {"reverse", seg.reverse == kNoSegment ? nlohmann::json() : nlohmann::json(seg.reverse)},
                                          {"name", seg.name}, {"has_roll", m.has_roll(i)}}}});
      ++rows;
    }
    const nlohmann::json fc = {{"type", "FeatureCollection"}, {"features", features}};
    std::fputs(fc.dump().c_str(), f);
  } else {
    std::fclose(f);
    fail("--format must be csv or geojson");
  }
  if (std::fclose(f) != 0) fail("error writing '" + a.out + "'");
  if (a.json) std::puts(nlohmann::json({{"out", a.out}, {"format", a.format}, {"records", rows}}).dump(2).c_str());
  else fmt::print("wrote {} {} records to {}\n", rows, a.format, a.out);
}

}  // namespace

void register_map_plot(CLI::App& map);

void register_map(CLI::App& app) {
  auto* map = app.add_subcommand("map", "Terrain attitude maps: synthesise, import surveys, inspect, export, plot");
  map->require_subcommand(1);

  auto sa = std::make_shared<SynthArgs>();
  auto* synth = map->add_subcommand("synth", "Synthesise a road network with ISO 8608 roughness and write a map file");
  synth->add_option("--network", sa->network, "loop | grid | random")->capture_default_str();
  synth->add_option("--length", sa->length_m, "Loop length, or random network total directed length [m]")
      ->capture_default_str()
      ->check(finite_positive(1e7));
  synth->add_option("--rows", sa->rows, "Grid: blocks north–south")->capture_default_str()->check(CLI::Range(1, 1000));
  synth->add_option("--cols", sa->cols, "Grid: blocks east–west")->capture_default_str()->check(CLI::Range(1, 1000));
  synth->add_option("--block", sa->block_m, "Grid: block size [m]")->capture_default_str()->check(finite_positive(1e5));
  synth->add_option("--roughness", sa->roughness, "ISO 8608 class A..E")->capture_default_str();
  synth->add_option("--spacing", sa->spacing_m, "Profile sample spacing [m]")->capture_default_str();
  synth->add_option("--seed", sa->seed, "Random seed (same seed, same map)")->capture_default_str();
  synth->add_flag("--roll", sa->roll, "Also synthesise roll (crown, superelevation, irregularity)");
  synth->add_flag("--two-way", sa->two_way, "Loop: add the reverse direction");
  synth->add_option("--out", sa->out, "Output map file (.db)")->required();
  synth->add_flag("--json", sa->json, "Print a JSON summary");
  synth->callback([sa] { run_synth(*sa); });

  auto ia = std::make_shared<ImportArgs>();
  auto* imp = map->add_subcommand("import-survey", "Build a map from GPS drive logs (one segment per CSV)");
  imp->add_option("files", ia->files, "Drive CSV files: t_s,lat_deg,lon_deg,elev_m[,pitch_deg,roll_deg]")
      ->required()->check(CLI::ExistingFile);
  imp->add_option("--col-time", ia->opt.columns.time, "Time column [s]")->capture_default_str();
  imp->add_option("--col-lat", ia->opt.columns.lat, "Latitude column [deg]")->capture_default_str();
  imp->add_option("--col-lon", ia->opt.columns.lon, "Longitude column [deg]")->capture_default_str();
  imp->add_option("--col-elev", ia->opt.columns.elev, "Elevation column [m]")->capture_default_str();
  imp->add_option("--col-pitch", ia->opt.columns.pitch, "Measured pitch column [deg] (default: pitch_deg if present)");
  imp->add_option("--col-roll", ia->opt.columns.roll, "Measured roll column [deg] (default: roll_deg if present)");
  imp->add_option("--col-quality", ia->opt.columns.quality,
                  "Keep only rows where this column is 1 (e.g. rtk_fixed: RTK-fixed attitude and position)");
  imp->add_option("--quality-guard", ia->opt.quality_guard_s, "With --col-quality: a row passing it within this many seconds of a failing one keeps its position but not its attitude (an RTK receiver flags a lost fix only after its attitude has degraded; 0: none)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 60.0));
  imp->add_flag("--passes", ia->opt.merge_passes,
                "The files are passes of one road: one segment along the first, the pitch averaged over the passes, "
                "their per-sample variance and the measured mismatch model stored (docs/SCIENCE.md \"Real roads\")");
  imp->add_option("--spacing", ia->opt.spacing_m, "Resampling step [m]")
      ->capture_default_str()
      ->check(finite_in(0.05, 50.0));
  imp->add_option("--max-gap", ia->opt.max_gap_m, "Longest GPS gap bridged by a straight line [m]")
      ->capture_default_str()
      ->check(finite_in(0.0, 1e5));
  imp->add_option("--smooth", ia->opt.elevation_sigma_m, "Elevation smoothing sigma along s [m]")
      ->capture_default_str()
      ->check(finite_in(0.0, 1000.0, false, true));
  imp->add_option("--out", ia->out, "Output map file (.db)")->required();
  imp->add_flag("--json", ia->json, "Print a JSON report");
  imp->callback([ia] { run_import(*ia); });

  auto info_args = std::make_shared<std::pair<std::string, bool>>("builtin", false);
  auto* info = map->add_subcommand("info", "Describe a map: size, length, spacing, origin, memory, pitch statistics");
  add_map_option(*info, &info_args->first);
  info->add_flag("--json", info_args->second, "JSON output");
  info->callback([info_args] { run_info(info_args->first, info_args->second); });

  auto ea = std::make_shared<ExportArgs>();
  auto* exp = map->add_subcommand("export", "Export a map as CSV samples or GeoJSON centrelines");
  add_map_option(*exp, &ea->map);
  exp->add_option("--format", ea->format, "csv | geojson")->capture_default_str();
  exp->add_option("--out", ea->out, "Output file")->required();
  exp->add_flag("--json", ea->json, "Print a JSON summary");
  exp->callback([ea] { run_export(*ea); });

  register_map_plot(*map);
}

}  // namespace terraloc::cli
