// Security document checks and the vendors' property names for them
// (Cyclone: dds/security/dds_security_api_defs.h; Fast DDS 2.9: the
// dds.sec.*.builtin.* names of its security documentation).
#include "wire/security.hpp"

#include <filesystem>
#include <fstream>

#include "wire/options.hpp"

namespace terraloc::wire {

bool SecurityFiles::enabled() const {
  return !identity_ca.empty() || !identity_certificate.empty() || !private_key.empty() ||
         !permissions_ca.empty() || !governance.empty() || !permissions.empty();
}

Status SecurityFiles::IsValid() const {
  if (!enabled()) return Status::Ok();
  const std::pair<const char*, const std::string*> files[] = {
      {"identity_ca", &identity_ca}, {"identity_certificate", &identity_certificate},
      {"private_key", &private_key}, {"permissions_ca", &permissions_ca},
      {"governance", &governance},   {"permissions", &permissions}};
  for (const auto& entry : files) {
    const char* key = entry.first;  // not a structured binding: clang 14 cannot capture those
    const std::string* path = entry.second;
    auto fail = [&](const std::string& m) {
      return Error{"security " + std::string(key) + ": " + m};
    };
    if (path->empty()) return fail("not set (all six security files are needed, or none)");
    std::error_code ec;
    if (!std::filesystem::is_regular_file(*path, ec)) return fail("'" + *path + "' is not a file");
    std::ifstream in(*path);
    if (!in || in.peek() == std::ifstream::traits_type::eof())
      return fail("'" + *path + "' cannot be read or is empty");
  }
  return Status::Ok();
}

SecurityFiles SecurityFiles::from_directory(const std::string& dir, const std::string& identity) {
  const std::filesystem::path d(dir), id = d / identity;
  return {(d / "identity_ca.pem").string(),   (id / "identity.pem").string(),
          (id / "identity_key.pem").string(), (d / "permissions_ca.pem").string(),
          (d / "governance.p7s").string(),    (id / "permissions.p7s").string()};
}

std::vector<std::pair<std::string, std::string>> security_properties(DdsVendor vendor,
                                                                     const SecurityFiles& f) {
  if (!f.enabled()) return {};
  const std::string scheme = vendor == DdsVendor::kFastDds ? "file://" : "file:";
  auto uri = [&](const std::string& p) {
    std::error_code ec;
    const auto abs = std::filesystem::absolute(p, ec);
    return scheme + (ec ? p : abs.lexically_normal().string());
  };
  if (vendor == DdsVendor::kFastDds) {
    return {{"dds.sec.auth.plugin", "builtin.PKI-DH"},
            {"dds.sec.auth.builtin.PKI-DH.identity_ca", uri(f.identity_ca)},
            {"dds.sec.auth.builtin.PKI-DH.identity_certificate", uri(f.identity_certificate)},
            {"dds.sec.auth.builtin.PKI-DH.private_key", uri(f.private_key)},
            {"dds.sec.access.plugin", "builtin.Access-Permissions"},
            {"dds.sec.access.builtin.Access-Permissions.permissions_ca", uri(f.permissions_ca)},
            {"dds.sec.access.builtin.Access-Permissions.governance", uri(f.governance)},
            {"dds.sec.access.builtin.Access-Permissions.permissions", uri(f.permissions)},
            {"dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC"}};
  }
  // Debian's libddsc finds the plugins by library name.
  return {{"dds.sec.auth.library.path", "dds_security_auth"},
          {"dds.sec.auth.library.init", "init_authentication"},
          {"dds.sec.auth.library.finalize", "finalize_authentication"},
          {"dds.sec.auth.identity_ca", uri(f.identity_ca)},
          {"dds.sec.auth.identity_certificate", uri(f.identity_certificate)},
          {"dds.sec.auth.private_key", uri(f.private_key)},
          {"dds.sec.access.library.path", "dds_security_ac"},
          {"dds.sec.access.library.init", "init_access_control"},
          {"dds.sec.access.library.finalize", "finalize_access_control"},
          {"dds.sec.access.permissions_ca", uri(f.permissions_ca)},
          {"dds.sec.access.governance", uri(f.governance)},
          {"dds.sec.access.permissions", uri(f.permissions)},
          {"dds.sec.crypto.library.path", "dds_security_crypto"},
          {"dds.sec.crypto.library.init", "init_crypto"},
          {"dds.sec.crypto.library.finalize", "finalize_crypto"}};
}

}  // namespace terraloc::wire
