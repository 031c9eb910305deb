// `terraloc map plot`: network picture (ENU metres, segment ids) over a pitch strip.
#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>

#include "cli/commands.hpp"
#include "cli/map_source.hpp"
#include "cli/plot.hpp"
#include "cli/sensor_options.hpp"

namespace terraloc::cli {
namespace {

struct PlotArgs {
  std::string map = "builtin", out;
  SegmentId segment = 0;
  bool json = false;
};

constexpr std::size_t kMaxLabels = 400;

void run_plot(const PlotArgs& a) {
  const AttitudeMap m = resolve_map(a.map);
  if (a.segment >= m.segment_count())
    fail(fmt::format("--segment {} does not exist (map has {} segments)", a.segment, m.segment_count()));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  DataBlock net{"net", {}}, sel{"sel", {}}, nodes{"nodes", {}}, pitch{"pitch", {}}, roll{"roll", {}};
  Eigen::Vector2d lo = m.node_xy(0), hi = lo;
  for (SegmentId i = 0; i < m.segment_count(); ++i) {
    for (const auto& p : m.polyline(i)) {
      net.rows.push_back({p.x(), p.y()});
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    net.rows.push_back({nan, nan});
  }
  for (const auto& p : m.polyline(a.segment)) sel.rows.push_back({p.x(), p.y()});
  for (NodeId n = 0; n < m.node_count(); ++n) nodes.rows.push_back({m.node_xy(n).x(), m.node_xy(n).y()});
  const double extent = std::max((hi - lo).maxCoeff(), 1.0);

  std::string labels;
  if (m.segment_count() <= kMaxLabels) {
    // Each directed segment's id sits right of its direction of travel, at mid-length.
    for (SegmentId i = 0; i < m.segment_count(); ++i) {
      const double L = m.segment(i).length_m;
      const Eigen::Vector2d p = m.xy(i, 0.5 * L), d = m.xy(i, std::min(L, 0.5 * L + 1.0)) - m.xy(i, std::max(0.0, 0.5 * L - 1.0));
      const Eigen::Vector2d right = d.norm() > 0 ? Eigen::Vector2d(d.y(), -d.x()).normalized() : Eigen::Vector2d::Zero();
      const Eigen::Vector2d q = p + 0.025 * extent * right;
      labels += fmt::format("set label '{}' at {:.2f},{:.2f} center font ',8' tc rgb '{}'\n", i, q.x(), q.y(),
                            i == a.segment ? "#c00000" : "#404040");
    }
  }
  const Segment& seg = m.segment(a.segment);
  const auto ps = m.pitch_samples(a.segment);
  const auto rs = m.roll_samples(a.segment);
  for (std::size_t k = 0; k < ps.size(); ++k) {
    pitch.rows.push_back({static_cast<double>(k) * seg.spacing_m, ps[k]});
    if (!rs.empty()) roll.rows.push_back({static_cast<double>(k) * seg.spacing_m, rs[k]});
  }
  const double pad = 0.06 * extent;
  std::string cmd = "set multiplot\n";
  cmd += "set origin 0,0.34\nset size 1,0.66\nset size ratio -1\n";
  cmd += fmt::format("set title '{} — {} nodes, {} segments, {:.2f} km (segment ids right of travel)'\n",
                     a.map == "builtin" ? "builtin map" : a.map, m.node_count(), m.segment_count(),
                     m.total_length_m() / 1000.0);
  cmd += fmt::format("set xrange [{}:{}]\nset yrange [{}:{}]\n", lo.x() - pad, hi.x() + pad, lo.y() - pad, hi.y() + pad);
  cmd += "set xlabel 'east [m]'\nset ylabel 'north [m]'\nset grid\nset key below\n" + labels;
  cmd += "plot $net with lines lc rgb '#7090b0' lw 2 notitle, $sel with lines lc rgb '#c00000' lw 3 "
         "title 'segment " + std::to_string(a.segment) + "', $nodes with points pt 7 ps 0.8 lc rgb 'black' title 'nodes'\n";
  cmd += "unset label\nset size ratio 0\nset autoscale\nset origin 0,0\nset size 1,0.34\n";
  cmd += fmt::format("set title 'segment {} ({}) node {} → {}, {:.1f} m'\n", a.segment, seg.name, seg.start, seg.end,
                     seg.length_m);
  cmd += "set xlabel 's [m]'\nset ylabel 'angle [deg]'\n";
  cmd += "plot $pitch with lines lc rgb '#c00000' title 'pitch'";
  cmd += rs.empty() ? "\n" : ", $roll with lines lc rgb '#2060a0' title 'roll'\n";
  cmd += "unset multiplot\n";
  std::vector<DataBlock> blocks{net, sel, nodes, pitch};
  if (!rs.empty()) blocks.push_back(roll);
  render_plot(a.out, blocks, cmd, 900, 1000);
  if (a.json) std::puts(nlohmann::json({{"out", a.out}, {"segment", a.segment}}).dump(2).c_str());
  else fmt::print("wrote {}\n", a.out);
}

}  // namespace

void register_map_plot(CLI::App& map) {
  auto pa = std::make_shared<PlotArgs>();
  auto* plot = map.add_subcommand("plot", "Plot the network (ENU metres, segment ids) and one segment's pitch profile");
  add_map_option(*plot, &pa->map);
  plot->add_option("--segment", pa->segment, "Segment whose pitch (and roll) strip is drawn")->capture_default_str();
  plot->add_option("--out", pa->out, "Output image (.png or .svg)")->required();
  plot->add_flag("--json", pa->json, "Print a JSON summary");
  plot->callback([pa] { run_plot(*pa); });
}

}  // namespace terraloc::cli
