// The shared DDS Security command-line options.
#include "cli/security_options.hpp"

namespace terraloc::cli {

void add_security_options(CLI::App* app, SecurityArgs& a, const std::string& default_identity) {
  a.identity = default_identity;
  const char* g = "DDS Security";
  app->add_option("--security-dir", a.dir, "Directory written by scripts/security-init (default: unsecured)")
      ->group(g);
  app->add_option("--identity", a.identity, "Identity (subdirectory) in --security-dir")
      ->capture_default_str()
      ->group(g);
  app->add_option("--security-identity-ca", a.files.identity_ca, "Identity CA certificate (PEM)")->group(g);
  app->add_option("--security-cert", a.files.identity_certificate, "This participant's certificate (PEM)")
      ->group(g);
  app->add_option("--security-key", a.files.private_key, "This participant's private key (PEM)")->group(g);
  app->add_option("--security-permissions-ca", a.files.permissions_ca, "Permissions CA certificate (PEM)")
      ->group(g);
  app->add_option("--security-governance", a.files.governance, "Signed governance document (S/MIME)")
      ->group(g);
  app->add_option("--security-permissions", a.files.permissions, "Signed permissions document (S/MIME)")
      ->group(g);
}

client::SecurityOptions security_files(const SecurityArgs& a) {
  client::SecurityOptions s;
  if (!a.dir.empty()) s = client::SecurityOptions::from_directory(a.dir, a.identity);
  auto over = [](std::string& out, const std::string& v) {
    if (!v.empty()) out = v;
  };
  over(s.identity_ca, a.files.identity_ca);
  over(s.identity_certificate, a.files.identity_certificate);
  over(s.private_key, a.files.private_key);
  over(s.permissions_ca, a.files.permissions_ca);
  over(s.governance, a.files.governance);
  over(s.permissions, a.files.permissions);
  return s;
}

}  // namespace terraloc::cli
