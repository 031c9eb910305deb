// Fuzz target: load_map() / read_map_meta() on an arbitrary file (an SQLite
// terrain map database, docs/FORMATS.md); a map that loads must answer every
// lookup the tracker and the server make without reading out of range.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "fuzz_input_file.hpp"
#include "map/map_store.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static terraloc::fuzz::InputFile file("map.db");
  const std::string& path = file.write(data, size);
  (void)terraloc::read_map_meta(path);
  auto m = terraloc::load_map(path);
  if (!m) {
    if (m.error().empty()) std::abort();  // every refusal names its reason
    return 0;
  }
  const terraloc::AttitudeMap& map = *m;
  for (terraloc::SegmentId id = 0; id < map.segment_count(); ++id) {
    const double len = map.segment(id).length_m;
    for (double s : {-1.0, 0.0, 0.37 * len, len, len + 1.0, std::nan("")}) {
      (void)map.pitch(id, s);
      (void)map.roll(id, s);
      (void)map.pitch_box_mean(id, s, 5.0);
      (void)map.xy(id, s);
      (void)map.latlon(id, s);
    }
  }
  for (terraloc::NodeId n = 0; n < map.node_count(); ++n) (void)map.outgoing(n).size();
  return 0;
}
