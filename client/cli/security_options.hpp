// DDS Security options shared by the DDS-using subcommands (sim, replay,
// load, ctl): a scripts/security-init directory + identity, or the six
// files one by one (explicit files override the directory's).
#pragma once

#include <CLI/CLI.hpp>
#include <string>

#include "terraloc/vehicle_client.hpp"

namespace terraloc::cli {

struct SecurityArgs {
  std::string dir, identity;
  client::SecurityOptions files;  ///< explicit --security-* file options
};

/// Adds --security-dir, --identity (default `default_identity`) and the
/// --security-{identity-ca,cert,key,permissions-ca,governance,permissions} options.
void add_security_options(CLI::App* app, SecurityArgs& a, const std::string& default_identity);

/// The files to use (all empty: unsecured).
client::SecurityOptions security_files(const SecurityArgs& a);

}  // namespace terraloc::cli
