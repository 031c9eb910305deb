// `terraloc`: the single command-line front end (CLI11 subcommands).
#include <cstdio>
#include <exception>

#include "cli/commands.hpp"

int main(int argc, char** argv) {
  CLI::App app{
      "terraloc — GPS-free vehicle localization from terrain attitude.\n"
      "Sensor noise simulation, Allan characterization, terrain maps, tracking and studies."};
  app.require_subcommand(1);
  app.set_version_flag("--version", "terraloc 0.1.0");
  terraloc::cli::register_imu(app);
  terraloc::cli::register_track(app);
  terraloc::cli::register_study(app);
  terraloc::cli::register_allan(app);
  terraloc::cli::register_map(app);
  terraloc::cli::register_sim(app);
  terraloc::cli::register_replay(app);
  terraloc::cli::register_load(app);
  terraloc::cli::register_ctl(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "terraloc: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
