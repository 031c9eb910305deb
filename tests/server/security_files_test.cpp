// SecurityFiles: all-or-none, every file readable, errors name the key and
// file; the properties use absolute file URIs in each vendor's scheme; the
// server configuration reads dds.security (directory and explicit files).
#include "wire/security.hpp"

#include <gtest/gtest.h>

#include <unistd.h>
#include <filesystem>
#include <fstream>
#include <map>

#include "wire/endpoints.hpp"
#include "server_config.hpp"

namespace terraloc::service {
namespace {

namespace fs = std::filesystem;

/// A scripts/security-init layout with placeholder contents (no crypto needed here).
fs::path make_layout(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("terraloc-sec-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d / "vehicle");
  for (const char* f : {"identity_ca.pem", "permissions_ca.pem", "governance.p7s", "vehicle/identity.pem",
                        "vehicle/identity_key.pem", "vehicle/permissions.p7s"})
    std::ofstream(d / f) << "x\n";
  return d;
}

TEST(SecurityFiles, EmptyIsUnsecuredAndValid) {
  SecurityFiles f;
  EXPECT_FALSE(f.enabled());
  EXPECT_EQ(f.IsValid().error(), "");
  EXPECT_TRUE(security_properties(DdsVendor::kCyclone, f).empty());
  EXPECT_TRUE(security_properties(DdsVendor::kFastDds, f).empty());
}

TEST(SecurityFiles, DirectoryLayoutIsValid) {
  const fs::path d = make_layout("ok");
  const auto f = SecurityFiles::from_directory(d.string(), "vehicle");
  EXPECT_EQ(f.identity_certificate, (d / "vehicle" / "identity.pem").string());
  EXPECT_EQ(f.governance, (d / "governance.p7s").string());
  EXPECT_EQ(f.IsValid().error(), "");
  fs::remove_all(d);
}

TEST(SecurityFiles, MissingFileIsNamed) {
  const fs::path d = make_layout("missing");
  fs::remove(d / "vehicle" / "permissions.p7s");
  std::string why;
  why = SecurityFiles::from_directory(d.string(), "vehicle").IsValid().error();
  EXPECT_FALSE(why.empty());
  EXPECT_NE(why.find("permissions"), std::string::npos) << why;
  EXPECT_NE(why.find((d / "vehicle" / "permissions.p7s").string()), std::string::npos) << why;
  // An identity that does not exist in the directory.
  why = SecurityFiles::from_directory(d.string(), "nobody").IsValid().error();
  EXPECT_FALSE(why.empty());
  EXPECT_NE(why.find("nobody"), std::string::npos) << why;
  fs::remove_all(d);
}

TEST(SecurityFiles, PartialSetIsAnError) {
  SecurityFiles f;
  f.identity_ca = "/etc/hostname";
  std::string why;
  why = f.IsValid().error();
  EXPECT_FALSE(why.empty());
  EXPECT_NE(why.find("identity_certificate"), std::string::npos) << why;
}

TEST(SecurityFiles, TransportRefusesBadFilesBeforeDds) {
  TransportOptions o;
  o.security.identity_ca = "/nonexistent/ca.pem";
  std::string why;
  why = o.IsValid().error();
  EXPECT_FALSE(why.empty());
  EXPECT_NE(why.find("/nonexistent/ca.pem"), std::string::npos) << why;
}

TEST(SecurityFiles, PropertiesUseAbsoluteUrisPerVendor) {
  const fs::path d = make_layout("props");
  const auto cwd = fs::current_path();
  fs::current_path(d);
  const auto f = SecurityFiles::from_directory(".", "vehicle");  // relative paths
  auto as_map = [](const std::vector<std::pair<std::string, std::string>>& v) {
    return std::map<std::string, std::string>(v.begin(), v.end());
  };
  auto fast = as_map(security_properties(DdsVendor::kFastDds, f));
  auto cyc = as_map(security_properties(DdsVendor::kCyclone, f));
  fs::current_path(cwd);
  const std::string abs = fs::canonical(d).string();
  EXPECT_EQ(fast["dds.sec.auth.plugin"], "builtin.PKI-DH");
  EXPECT_EQ(fast["dds.sec.access.plugin"], "builtin.Access-Permissions");
  EXPECT_EQ(fast["dds.sec.crypto.plugin"], "builtin.AES-GCM-GMAC");
  EXPECT_EQ(fast["dds.sec.auth.builtin.PKI-DH.identity_ca"], "file://" + abs + "/identity_ca.pem");
  EXPECT_EQ(fast["dds.sec.access.builtin.Access-Permissions.permissions"],
            "file://" + abs + "/vehicle/permissions.p7s");
  EXPECT_EQ(cyc["dds.sec.auth.identity_certificate"], "file:" + abs + "/vehicle/identity.pem");
  EXPECT_EQ(cyc["dds.sec.access.governance"], "file:" + abs + "/governance.p7s");
  EXPECT_EQ(cyc["dds.sec.crypto.library.path"], "dds_security_crypto");
  EXPECT_EQ(cyc.size(), 15u);
  EXPECT_EQ(fast.size(), 9u);
  fs::remove_all(d);
}

TEST(SecurityConfig, DirectoryRelativeToTheConfigFileAndExplicitOverride) {
  const fs::path d = make_layout("cfg");
  const fs::path cfg = d / "server.json";
  std::ofstream(cfg) << R"({"dds": {"security": {"dir": ".", "identity": "vehicle",
                                                 "governance": "/elsewhere/governance.p7s"}}})";
  auto c = load_server_config(cfg.string(), ServerConfig{});
  ASSERT_TRUE(c.ok()) << c.error();
  EXPECT_EQ(fs::path(c->transport.security.identity_certificate).lexically_normal(),
            (d / "vehicle" / "identity.pem").lexically_normal());
  EXPECT_EQ(c->transport.security.governance, "/elsewhere/governance.p7s");
  std::string why;
  why = c->IsValid().error();
  EXPECT_FALSE(why.empty());  // /elsewhere does not exist
  EXPECT_NE(why.find("/elsewhere/governance.p7s"), std::string::npos) << why;
  fs::remove_all(d);
}

TEST(SecurityConfig, UnknownKeyIsNamed) {
  const fs::path d = make_layout("cfgkey");
  const fs::path cfg = d / "server.yaml";
  std::ofstream(cfg) << "dds:\n  security:\n    certificate: a.pem\n";
  auto c = load_server_config(cfg.string(), ServerConfig{});
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.error().find("dds.security.certificate"), std::string::npos) << c.error();
  fs::remove_all(d);
}

}  // namespace
}  // namespace terraloc::service
