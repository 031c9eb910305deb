// terraloc-server: parses the command line, merges it over the configuration
// file, and runs a ServerApp until SIGINT/SIGTERM (server/app/).
#include <signal.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>
#include <memory>

#include "app/cli_overrides.hpp"
#include "app/command_line.hpp"
#include "app/server_app.hpp"
#include "session/log_format.hpp"

int main(int argc, char** argv) {
  using namespace terraloc::service;
  // Block the stop signals in every thread (DDS threads inherit this mask);
  // the main thread takes them synchronously with sigtimedwait.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  CommandLine line;
  CLI::App cli{
      "terraloc-server — tracks every vehicle that publishes attitude, publishes position estimates"};
  add_server_flags(cli, line);
  try {
    cli.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = cli.exit(e);                 // prints the help, the version or the error
    return rc == 0 ? kExitOk : kExitBadConfig;  // a bad flag exits like a bad configuration
  }
  if (line.print_config) {
    std::puts(default_config_json().c_str());
    return kExitOk;
  }
  spdlog::set_level(spdlog::level::from_str(line.log_level));
  spdlog::set_formatter(std::make_unique<OneLineFormatter>());  // no record spans lines
  try {
    auto cfg = effective_server_config(line);
    if (!cfg) {
      spdlog::critical("{}", cfg.error());
      return kExitBadConfig;
    }
    ServerApp app(std::move(cfg).value());
    if (line.check_config) return app.check_config(line.config);
    if (const int rc = app.start(); rc != kExitOk) return rc;
    return app.run(signals);
  } catch (const std::exception& e) {
    spdlog::critical("{}", e.what());
    return kExitError;
  }
}
