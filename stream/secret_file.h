// Reading the small files the server and the CLI are given by flag: TLS certificates and
// keys (PEM) and bearer-token files. Header-only, shared by both.
#pragma once

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>

namespace hexmesh::stream {

// Reads `path` whole into *contents. On failure returns false with *error naming the flag and
// the file, e.g. "--tls-key /etc/k.pem: cannot read: No such file or directory"; an empty file
// is an error too. trim_newline drops trailing "\n" / "\r\n" (token files end in one).
inline bool ReadSecretFile(const std::string& flag, const std::string& path, bool trim_newline, std::string* contents,
                           std::string* error) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    *error = flag + " " + path + ": cannot read: " + std::strerror(errno);
    return false;
  }
  std::ostringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) {
    *error = flag + " " + path + ": cannot read: " + std::strerror(errno);
    return false;
  }
  *contents = buffer.str();
  if (trim_newline) {
    while (!contents->empty() && (contents->back() == '\n' || contents->back() == '\r')) contents->pop_back();
  }
  if (contents->empty()) {
    *error = flag + " " + path + ": the file is empty";
    return false;
  }
  return true;
}

// A bearer token as sent in "authorization: Bearer <token>" metadata: printable ASCII, no
// spaces. Returns "" when valid, else what is wrong.
inline std::string CheckBearerToken(const std::string& token) {
  for (unsigned char c : token) {
    if (c <= 0x20 || c >= 0x7f) return "the token has a space, a control or a non-ASCII character";
  }
  return "";
}

}  // namespace hexmesh::stream
