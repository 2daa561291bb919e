#include "server/security.h"

#include <openssl/bio.h>
#include <openssl/err.h>
#include <openssl/evp.h>
#include <openssl/pem.h>
#include <openssl/x509.h>

#include <cctype>
#include <cstddef>
#include <memory>

#include "stream/secret_file.h"

namespace hexmesh::server {
namespace {

bool ReadPem(const std::string& flag, const std::string& path, const char* marker, const char* what,
             std::string* pem, std::string* error) {
  if (!stream::ReadSecretFile(flag, path, /*trim_newline=*/false, pem, error)) return false;
  if (pem->find(marker) == std::string::npos) {
    *error = flag + " " + path + ": not a PEM " + what + " (no \"" + marker + "\" line)";
    return false;
  }
  return true;
}

std::string OpenSslError() {
  const unsigned long code = ERR_get_error();
  ERR_clear_error();
  if (code == 0) return "unknown error";
  const char* reason = ERR_reason_error_string(code);
  return reason != nullptr ? reason : "error " + std::to_string(code);
}

using Bio = std::unique_ptr<BIO, decltype(&BIO_free)>;
using Cert = std::unique_ptr<X509, decltype(&X509_free)>;
using Key = std::unique_ptr<EVP_PKEY, decltype(&EVP_PKEY_free)>;

Cert ParseCert(const std::string& pem) {
  Bio bio(BIO_new_mem_buf(pem.data(), static_cast<int>(pem.size())), &BIO_free);
  return Cert(bio ? PEM_read_bio_X509(bio.get(), nullptr, nullptr, nullptr) : nullptr, &X509_free);
}

// No passphrase prompt: an encrypted key fails to load instead of waiting on the terminal.
int NoPassphrase(char* /*buf*/, int /*size*/, int /*rwflag*/, void* /*u*/) { return 0; }

// OpenSSL parses what gRPC will load, so a bad file is a usage error before anything binds.
bool CheckPem(const std::string& cert_file, const std::string& key_file, const std::string& client_ca_file,
              const SecurityConfig& config, std::string* error) {
  ERR_clear_error();
  if (!config.cert_pem.empty()) {
    Cert cert = ParseCert(config.cert_pem);
    if (!cert) {
      *error = "--tls-cert " + cert_file + ": not a readable certificate: " + OpenSslError();
      return false;
    }
    Bio bio(BIO_new_mem_buf(config.key_pem.data(), static_cast<int>(config.key_pem.size())), &BIO_free);
    Key key(bio ? PEM_read_bio_PrivateKey(bio.get(), nullptr, &NoPassphrase, nullptr) : nullptr, &EVP_PKEY_free);
    if (!key) {
      *error = "--tls-key " + key_file + ": not a readable private key (encrypted keys are not supported): " +
               OpenSslError();
      return false;
    }
    if (X509_check_private_key(cert.get(), key.get()) != 1) {
      ERR_clear_error();
      *error = "--tls-key " + key_file + ": not the private key of the certificate in --tls-cert " + cert_file;
      return false;
    }
  }
  if (!config.client_ca_pem.empty() && !ParseCert(config.client_ca_pem)) {
    *error = "--tls-client-ca " + client_ca_file + ": not a readable certificate: " + OpenSslError();
    return false;
  }
  return true;
}

}  // namespace

bool LoadSecurity(const std::string& cert_file, const std::string& key_file, const std::string& client_ca_file,
                  const std::string& token_file, SecurityConfig* config, std::string* error) {
  *config = SecurityConfig{};
  if (!cert_file.empty() && key_file.empty()) {
    *error = "--tls-cert " + cert_file + " needs --tls-key FILE (the certificate's private key)";
    return false;
  }
  if (cert_file.empty() && !key_file.empty()) {
    *error = "--tls-key " + key_file + " needs --tls-cert FILE (the server's certificate)";
    return false;
  }
  if (cert_file.empty() && !client_ca_file.empty()) {
    *error = "--tls-client-ca " + client_ca_file + " needs --tls-cert and --tls-key (mutual TLS is TLS first)";
    return false;
  }
  if (!cert_file.empty()) {
    if (!ReadPem("--tls-cert", cert_file, "-----BEGIN CERTIFICATE-----", "certificate", &config->cert_pem, error) ||
        !ReadPem("--tls-key", key_file, "PRIVATE KEY-----", "private key", &config->key_pem, error)) {
      return false;
    }
  }
  if (!client_ca_file.empty() &&
      !ReadPem("--tls-client-ca", client_ca_file, "-----BEGIN CERTIFICATE-----", "certificate",
               &config->client_ca_pem, error)) {
    return false;
  }
  if (!CheckPem(cert_file, key_file, client_ca_file, *config, error)) return false;
  if (!token_file.empty()) {
    if (!stream::ReadSecretFile("--auth-token-file", token_file, /*trim_newline=*/true, &config->token, error)) {
      return false;
    }
    if (const std::string bad = stream::CheckBearerToken(config->token); !bad.empty()) {
      *error = "--auth-token-file " + token_file + ": " + bad;
      return false;
    }
  }
  return true;
}

std::shared_ptr<grpc::ServerCredentials> MakeServerCredentials(const SecurityConfig& config) {
  if (config.cert_pem.empty()) return grpc::InsecureServerCredentials();
  grpc::SslServerCredentialsOptions options(config.client_ca_pem.empty()
                                                ? GRPC_SSL_DONT_REQUEST_CLIENT_CERTIFICATE
                                                : GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY);
  options.pem_root_certs = config.client_ca_pem;
  options.pem_key_cert_pairs.push_back({config.key_pem, config.cert_pem});
  return grpc::SslServerCredentials(options);
}

bool ConstantTimeEquals(const std::string& a, const std::string& b) {
  // Every byte of b is looked at whatever a is; no early exit.
  volatile unsigned char diff = a.size() == b.size() ? 0 : 1;
  for (std::size_t i = 0; i < b.size(); ++i) {
    const unsigned char x = i < a.size() ? static_cast<unsigned char>(a[i]) : 0;
    diff = static_cast<unsigned char>(diff | (x ^ static_cast<unsigned char>(b[i])));
  }
  return diff == 0;
}

grpc::Status CheckToken(const std::string& token, const grpc::ServerContextBase& context) {
  if (token.empty()) return grpc::Status::OK;
  const auto& metadata = context.client_metadata();
  const auto it = metadata.find("authorization");
  if (it == metadata.end()) {
    return grpc::Status(grpc::StatusCode::UNAUTHENTICATED,
                        "no \"authorization: Bearer <token>\" metadata: this server needs a token");
  }
  const std::string value(it->second.data(), it->second.size());
  static constexpr char kScheme[] = "bearer ";
  constexpr std::size_t kSchemeLength = sizeof kScheme - 1;
  bool scheme_ok = value.size() > kSchemeLength;
  for (std::size_t i = 0; scheme_ok && i < kSchemeLength; ++i) {
    scheme_ok = std::tolower(static_cast<unsigned char>(value[i])) == kScheme[i];
  }
  if (!scheme_ok) {
    return grpc::Status(grpc::StatusCode::UNAUTHENTICATED, "the authorization metadata is not \"Bearer <token>\"");
  }
  if (!ConstantTimeEquals(value.substr(kSchemeLength), token)) {
    return grpc::Status(grpc::StatusCode::UNAUTHENTICATED, "invalid token");
  }
  return grpc::Status::OK;
}

}  // namespace hexmesh::server
