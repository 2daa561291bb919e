#include "client/connection.h"

#include <algorithm>
#include <random>
#include <vector>

#include <grpcpp/create_channel.h>
#include <grpcpp/security/credentials.h>
#include <grpcpp/support/channel_arguments.h>

#include "stream/secret_file.h"

namespace hexmesh::cli {
namespace {

bool ReadPem(const std::string& flag, const std::string& path, const char* marker, std::string* pem,
             std::string* error) {
  if (!stream::ReadSecretFile(flag, path, /*trim_newline=*/false, pem, error)) return false;
  if (pem->find(marker) == std::string::npos) {
    *error = flag + " " + path + ": not PEM (no \"" + marker + "\" line)";
    return false;
  }
  return true;
}

// "ipv4:A,B,C" (or ipv6:) in a random order. A CLI run makes one call, and round_robin gives
// it the first address that connects, which is usually the first listed: shuffled, runs
// spread over every address.
std::string Shuffled(const std::string& target) {
  const std::size_t colon = target.find(':');
  if (colon == std::string::npos || target.find(',') == std::string::npos) return target;
  const std::string scheme = target.substr(0, colon);
  if (scheme != "ipv4" && scheme != "ipv6") return target;
  std::vector<std::string> addresses;
  for (std::size_t start = colon + 1;;) {
    const std::size_t comma = target.find(',', start);
    addresses.push_back(target.substr(start, comma == std::string::npos ? std::string::npos : comma - start));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  std::mt19937 random(std::random_device{}());
  std::shuffle(addresses.begin(), addresses.end(), random);
  std::string out = scheme + ":";
  for (std::size_t i = 0; i < addresses.size(); ++i) out += (i == 0 ? "" : ",") + addresses[i];
  return out;
}

}  // namespace

bool LoadConnection(const std::string& target, const ConnectionFlags& flags, const char* token_env,
                    Connection* connection, std::string* error) {
  connection->target = target;
  connection->lb = flags.lb;
  if (target.find(',') != std::string::npos && target.rfind("ipv4:", 0) != 0 && target.rfind("ipv6:", 0) != 0) {
    *error = "--server " + target +
             ": several addresses need the ipv4: or ipv6: scheme, e.g. ipv4:10.0.0.5:50051,10.0.0.6:50051";
    return false;
  }
  if (flags.lb != "pick_first" && flags.lb != "round_robin") {
    *error = "--lb " + flags.lb + ": use pick_first or round_robin";
    return false;
  }
  if (flags.tls_cert.empty() != flags.tls_key.empty()) {
    *error = flags.tls_cert.empty() ? "--tls-key " + flags.tls_key + " needs --tls-cert FILE (the client certificate)"
                                    : "--tls-cert " + flags.tls_cert + " needs --tls-key FILE (its private key)";
    return false;
  }
  connection->tls = !flags.tls_ca.empty() || !flags.tls_cert.empty();
  if (!flags.tls_ca.empty() &&
      !ReadPem("--tls-ca", flags.tls_ca, "-----BEGIN CERTIFICATE-----", &connection->ca_pem, error)) {
    return false;
  }
  if (!flags.tls_cert.empty() &&
      (!ReadPem("--tls-cert", flags.tls_cert, "-----BEGIN CERTIFICATE-----", &connection->cert_pem, error) ||
       !ReadPem("--tls-key", flags.tls_key, "PRIVATE KEY-----", &connection->key_pem, error))) {
    return false;
  }
  if (!flags.auth_token_file.empty()) {
    if (!stream::ReadSecretFile("--auth-token-file", flags.auth_token_file, /*trim_newline=*/true,
                                &connection->token, error)) {
      return false;
    }
    if (const std::string bad = stream::CheckBearerToken(connection->token); !bad.empty()) {
      *error = "--auth-token-file " + flags.auth_token_file + ": " + bad;
      return false;
    }
  } else if (token_env != nullptr && *token_env != '\0') {
    connection->token = token_env;
    while (!connection->token.empty() && (connection->token.back() == '\n' || connection->token.back() == '\r')) {
      connection->token.pop_back();
    }
    if (const std::string bad = stream::CheckBearerToken(connection->token); !bad.empty()) {
      *error = "$HEXMESH_TOKEN: " + bad;
      return false;
    }
  }
  return true;
}

std::string ServiceConfigJson(const std::string& lb) {
  // Retried before the response starts: a call that reached a dead or draining replica goes
  // to another (round_robin) or reconnects (pick_first). 0.1 + 0.2 + 0.4 + 0.8 s of backoff
  // at most, jittered.
  return R"({"loadBalancingConfig": [{")" + lb + R"(": {}}],
 "methodConfig": [{
  "name": [{"service": "hexmesh.v1.MeshService"}, {"service": "grpc.health.v1.Health"}],
  "retryPolicy": {"maxAttempts": )" +
         std::to_string(kRetryAttempts) + R"(, "initialBackoff": "0.1s", "maxBackoff": "1s",
                  "backoffMultiplier": 2, "retryableStatusCodes": ["UNAVAILABLE"]}}]})";
}

std::shared_ptr<grpc::Channel> MakeChannel(const Connection& connection) {
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(-1);  // chunks are at most MeshRequest.chunk_bytes (<= 64 MiB)
  args.SetMaxSendMessageSize(-1);     // the server has its own --max-request-bytes
  args.SetServiceConfigJSON(ServiceConfigJson(connection.lb));
  args.SetInt(GRPC_ARG_ENABLE_RETRIES, 1);
  // gRPC keeps the request for a retry only up to this size (default 256 KiB); past it the
  // call is not retried. Requests are model files, usually a few kB.
  args.SetInt(GRPC_ARG_PER_RPC_RETRY_BUFFER_SIZE, 64 << 20);
  std::shared_ptr<grpc::ChannelCredentials> credentials;
  if (connection.tls) {
    grpc::SslCredentialsOptions ssl;
    ssl.pem_root_certs = connection.ca_pem;
    ssl.pem_private_key = connection.key_pem;
    ssl.pem_cert_chain = connection.cert_pem;
    credentials = grpc::SslCredentials(ssl);
  } else {
    credentials = grpc::InsecureChannelCredentials();
  }
  const std::string target = connection.lb == "round_robin" ? Shuffled(connection.target) : connection.target;
  return grpc::CreateCustomChannel(target, credentials, args);
}

void AddCredentials(const Connection& connection, grpc::ClientContext* context) {
  if (!connection.token.empty()) context->AddMetadata("authorization", "Bearer " + connection.token);
}

}  // namespace hexmesh::cli
