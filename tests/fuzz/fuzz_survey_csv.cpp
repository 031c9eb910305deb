// Fuzz target: survey import (GPS drive log CSV -> terrain map) on one
// arbitrary file with the default options.
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "fuzz_input_file.hpp"
#include "map/survey_import.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static terraloc::fuzz::InputFile file("drive.csv");
  const std::string& path = file.write(data, size);
  auto r = terraloc::import_surveys({path}, terraloc::SurveyOptions{});
  if (!r && r.error().empty()) std::abort();  // every refusal names its reason
  if (r && r->map.segment_count() != 1) std::abort();  // one drive, one segment
  // A drive no longer than the bound, its samples within the sample limit.
  if (r && (r->reports[0].length_m > terraloc::SurveyOptions{}.max_length_m ||
            r->map.pitch_samples(0).size() > terraloc::kMaxSurveySamples + 1))
    std::abort();
  return 0;
}
