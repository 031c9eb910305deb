// DDS Security (OMG DDS Security 1.1 builtin plugins: PKI-DH authentication,
// Access-Permissions, AES-GCM-GMAC) for one participant: the six documents it
// needs and the participant properties each vendor expects for them.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "core/status.hpp"

namespace terraloc::wire {

enum class DdsVendor;

/// File paths of one participant's security documents. All empty: unsecured.
struct SecurityFiles {
  std::string identity_ca;           ///< CA certificate that signed every identity (PEM)
  std::string identity_certificate;  ///< this participant's certificate (PEM)
  std::string private_key;           ///< its private key (PEM, unencrypted)
  std::string permissions_ca;        ///< CA certificate that signed governance and permissions
  std::string governance;            ///< signed domain governance (S/MIME)
  std::string permissions;           ///< signed permissions of this identity (S/MIME)

  /// True when any path is set.
  bool enabled() const;
  /// Unsecured (all empty), or all six set and each a readable regular file;
  /// the reason names the missing key or the file.
  Status IsValid() const;

  /// The layout of scripts/security-init: DIR/identity_ca.pem,
  /// DIR/permissions_ca.pem, DIR/governance.p7s and
  /// DIR/IDENTITY/{identity.pem, identity_key.pem, permissions.p7s}.
  static SecurityFiles from_directory(const std::string& dir, const std::string& identity);
};

/// Participant properties enabling the builtin plugins with `f` (absolute
/// file URIs: Fast DDS wants file://, Cyclone file:). Empty when !f.enabled().
std::vector<std::pair<std::string, std::string>> security_properties(DdsVendor vendor,
                                                                     const SecurityFiles& f);

}  // namespace terraloc::wire
