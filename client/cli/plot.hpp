// Plot output through gnuplot: the caller writes the plot commands and inline
// data blocks; this picks the terminal from the file extension and runs it.
#pragma once

#include <string>
#include <vector>

namespace terraloc::cli {

/// A named gnuplot data block ($name << EOD ... EOD) of whitespace columns.
struct DataBlock {
  std::string name;                       ///< without the '$'
  std::vector<std::vector<double>> rows;  ///< NaN rows become blank lines (gaps)
};

/// Renders `commands` (gnuplot syntax, may reference the blocks as $name) to
/// `out_path` (.png or .svg). Throws std::runtime_error with gnuplot's message
/// if gnuplot is missing or fails.
void render_plot(const std::string& out_path, const std::vector<DataBlock>& blocks,
                 const std::string& commands, int width = 900, int height = 600);

}  // namespace terraloc::cli
