// hexmesh-server's transport security and call authentication:
//   --tls-cert FILE --tls-key FILE [--tls-client-ca FILE]  TLS, mutual with the client CA
//     (clients must then present a certificate it signed);
//   --auth-token-file FILE  every MeshService call needs "authorization: Bearer <token>"
//     metadata, else UNAUTHENTICATED; the token is compared in constant time.
// grpc.health.v1 is exempt from the token (probes carry none): only MeshService checks it.
#pragma once

#include <memory>
#include <string>

#include <grpcpp/security/server_credentials.h>
#include <grpcpp/server_context.h>
#include <grpcpp/support/status.h>

namespace hexmesh::server {

// The files' contents, read and checked before the server binds anything.
struct SecurityConfig {
  std::string cert_pem;       // "" = plaintext
  std::string key_pem;
  std::string client_ca_pem;  // "" = no client certificates asked for
  std::string token;          // "" = no token needed
};

// Reads the files the flags name (any may be ""); false with a message naming the flag and
// the file when a file is unreadable, empty or not what it should be, or when the flags do
// not go together (--tls-cert without --tls-key, --tls-client-ca without --tls-cert).
bool LoadSecurity(const std::string& cert_file, const std::string& key_file, const std::string& client_ca_file,
                  const std::string& token_file, SecurityConfig* config, std::string* error);

// TLS credentials when cert_pem is set, else insecure ones.
std::shared_ptr<grpc::ServerCredentials> MakeServerCredentials(const SecurityConfig& config);

// OK when no token is configured or the call carries "authorization: Bearer <token>" with
// the right token; else UNAUTHENTICATED.
grpc::Status CheckToken(const std::string& token, const grpc::ServerContextBase& context);

// a == b in time that depends only on the length of b (the secret).
bool ConstantTimeEquals(const std::string& a, const std::string& b);

}  // namespace hexmesh::server
