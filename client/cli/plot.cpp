// gnuplot runner used by every `terraloc ... --plot` option.
#include "cli/plot.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <unistd.h>

namespace terraloc::cli {

void render_plot(const std::string& out_path, const std::vector<DataBlock>& blocks,
                 const std::string& commands, int width, int height) {
  const std::string ext = std::filesystem::path(out_path).extension().string();
  std::ostringstream s;
  s.precision(12);
  if (ext == ".png") {
    s << "set terminal pngcairo size " << width << "," << height << " enhanced font 'Sans,10'\n";
  } else if (ext == ".svg") {
    s << "set terminal svg size " << width << "," << height << " enhanced font 'Sans,10' background rgb 'white'\n";
  } else {
    throw std::runtime_error("plot file '" + out_path + "': extension must be .png or .svg");
  }
  s << "set output '" << out_path << "'\n";
  for (const auto& b : blocks) {
    s << "$" << b.name << " << EOD\n";
    for (const auto& row : b.rows) {
      bool gap = row.empty() || std::isnan(row[0]);
      if (!gap)
        for (std::size_t i = 0; i < row.size(); ++i) s << (i ? " " : "") << row[i];
      s << "\n";
    }
    s << "EOD\n";
  }
  s << commands << "\nunset output\n";

  char tmpl[] = "/tmp/terraloc-plot-XXXXXX";
  const int fd = mkstemp(tmpl);
  if (fd < 0) throw std::runtime_error("cannot create a temporary gnuplot script");
  close(fd);
  {
    std::ofstream f(tmpl);
    f << s.str();
  }
  const std::string err_file = std::string(tmpl) + ".err";
  const std::string cmd = "gnuplot '" + std::string(tmpl) + "' 2> '" + err_file + "'";
  const int rc = std::system(cmd.c_str());
  std::ifstream ef(err_file);
  std::stringstream es;
  es << ef.rdbuf();
  std::filesystem::remove(tmpl);
  std::filesystem::remove(err_file);
  if (rc != 0) {
    throw std::runtime_error("gnuplot failed writing '" + out_path + "'" +
                             (es.str().empty() ? std::string(" (is gnuplot installed? run scripts/setup)")
                                               : ": " + es.str()));
  }
}

}  // namespace terraloc::cli
