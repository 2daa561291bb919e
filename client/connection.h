// How the CLI reaches a hexmesh-server: the gRPC target (one HOST:PORT, several addresses
// "ipv4:127.0.0.1:5001,127.0.0.1:5002", or "dns:///NAME:PORT"), the load-balancing policy,
// TLS (--tls-ca, --tls-cert, --tls-key), the bearer token (--auth-token-file or
// $HEXMESH_TOKEN) and the service config with the retry policy for UNAVAILABLE.
#pragma once

#include <memory>
#include <string>

#include <grpcpp/channel.h>
#include <grpcpp/client_context.h>

namespace hexmesh::cli {

// The flags, as given.
struct ConnectionFlags {
  std::string lb = "pick_first";  // or "round_robin"
  std::string tls_ca, tls_cert, tls_key;
  std::string auth_token_file;    // "" = $HEXMESH_TOKEN when set
};

struct Connection {
  std::string target;
  std::string lb = "pick_first";
  bool tls = false;
  std::string ca_pem, cert_pem, key_pem;  // ca "" = the system's roots
  std::string token;                      // "" = none
};

// gRPC's retries (the service config): UNAVAILABLE is retried up to this many attempts in
// all, with exponential backoff, before the response started.
inline constexpr int kRetryAttempts = 5;

// Reads and checks the files; false with a message naming the flag and the file (the CLI
// then exits 2). `token_env` is $HEXMESH_TOKEN (nullptr when unset).
bool LoadConnection(const std::string& target, const ConnectionFlags& flags, const char* token_env,
                    Connection* connection, std::string* error);

// The service config JSON: the policy and the retry policy of MeshService and health.
std::string ServiceConfigJson(const std::string& lb);

std::shared_ptr<grpc::Channel> MakeChannel(const Connection& connection);

// The bearer token, when there is one, as "authorization" metadata of the call.
void AddCredentials(const Connection& connection, grpc::ClientContext* context);

}  // namespace hexmesh::cli
