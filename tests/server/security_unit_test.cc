// Unit tests of server/security.h and stream/secret_file.h: the token compare, the flag
// combinations and the files LoadSecurity refuses, token trimming. (The handshakes and the
// UNAUTHENTICATED answers are tested end to end in security_test.py.)
#include <cstdio>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "server/security.h"
#include "stream/secret_file.h"

namespace hexmesh::server {
namespace {

std::string TempFile(const std::string& name, const std::string& contents) {
  const std::string path = ::testing::TempDir() + "/security_unit_" + name;
  std::ofstream(path, std::ios::binary) << contents;
  return path;
}

TEST(ConstantTimeEquals, ComparesWholeStrings) {
  EXPECT_TRUE(ConstantTimeEquals("s3cret-token", "s3cret-token"));
  EXPECT_FALSE(ConstantTimeEquals("s3cret-tokeN", "s3cret-token"));
  EXPECT_FALSE(ConstantTimeEquals("S3cret-token", "s3cret-token"));
  EXPECT_FALSE(ConstantTimeEquals("s3cret", "s3cret-token"));         // a prefix
  EXPECT_FALSE(ConstantTimeEquals("s3cret-token-and-more", "s3cret-token"));
  EXPECT_FALSE(ConstantTimeEquals("", "s3cret-token"));
  EXPECT_FALSE(ConstantTimeEquals(std::string("s3cret-token\0", 13), "s3cret-token"));
  EXPECT_TRUE(ConstantTimeEquals("", ""));
}

TEST(LoadSecurity, FlagsThatDoNotGoTogether) {
  SecurityConfig config;
  std::string error;
  EXPECT_FALSE(LoadSecurity("c.pem", "", "", "", &config, &error));
  EXPECT_NE(error.find("--tls-cert c.pem needs --tls-key"), std::string::npos) << error;
  EXPECT_FALSE(LoadSecurity("", "k.pem", "", "", &config, &error));
  EXPECT_NE(error.find("--tls-key k.pem needs --tls-cert"), std::string::npos) << error;
  EXPECT_FALSE(LoadSecurity("", "", "ca.pem", "", &config, &error));
  EXPECT_NE(error.find("--tls-client-ca ca.pem needs --tls-cert"), std::string::npos) << error;
  EXPECT_TRUE(LoadSecurity("", "", "", "", &config, &error)) << error;  // plaintext, no token
  EXPECT_TRUE(config.cert_pem.empty() && config.token.empty());
}

TEST(LoadSecurity, Files) {
  SecurityConfig config;
  std::string error;
  EXPECT_FALSE(LoadSecurity("/nonexistent/c.pem", "/nonexistent/k.pem", "", "", &config, &error));
  EXPECT_NE(error.find("--tls-cert /nonexistent/c.pem: cannot read"), std::string::npos) << error;
  const std::string not_pem = TempFile("not.pem", "hello\n");
  EXPECT_FALSE(LoadSecurity(not_pem, not_pem, "", "", &config, &error));
  EXPECT_NE(error.find("not a PEM certificate"), std::string::npos) << error;
  const std::string fake = TempFile("fake.pem", "-----BEGIN CERTIFICATE-----\nAAAA\n-----END CERTIFICATE-----\n");
  const std::string key = TempFile("fake.key", "-----BEGIN PRIVATE KEY-----\nAAAA\n-----END PRIVATE KEY-----\n");
  EXPECT_FALSE(LoadSecurity(fake, key, "", "", &config, &error));
  EXPECT_NE(error.find("--tls-cert " + fake + ": not a readable certificate"), std::string::npos) << error;

  const std::string token = TempFile("token", "tok-123\r\n");
  EXPECT_TRUE(LoadSecurity("", "", "", token, &config, &error)) << error;
  EXPECT_EQ(config.token, "tok-123");
  EXPECT_FALSE(LoadSecurity("", "", "", TempFile("empty", ""), &config, &error));
  EXPECT_NE(error.find("the file is empty"), std::string::npos) << error;
  EXPECT_FALSE(LoadSecurity("", "", "", TempFile("newline", "\n\n"), &config, &error));
  EXPECT_NE(error.find("the file is empty"), std::string::npos) << error;
  EXPECT_FALSE(LoadSecurity("", "", "", TempFile("spaced", "two words"), &config, &error));
  EXPECT_NE(error.find("--auth-token-file"), std::string::npos) << error;
  EXPECT_NE(error.find("space"), std::string::npos) << error;
}

TEST(CheckBearerToken, PrintableAsciiOnly) {
  EXPECT_EQ(stream::CheckBearerToken("abc-DEF_123.~+/="), "");
  EXPECT_NE(stream::CheckBearerToken("a b"), "");
  EXPECT_NE(stream::CheckBearerToken("a\tb"), "");
  EXPECT_NE(stream::CheckBearerToken("caf\xc3\xa9"), "");
}

}  // namespace
}  // namespace hexmesh::server
