#include <charconv>
#include <cmath>

#include "io/writer_internal.h"

namespace hexmesh::io::internal {

namespace {
constexpr std::size_t kCapacity = std::size_t{1} << 20;
}

OutBuffer::OutBuffer(std::ostream& out) : out_(out), buf_(kCapacity) {}

OutBuffer::~OutBuffer() { Flush(); }

void OutBuffer::Flush() {
  if (used_ > 0) {
    out_.write(buf_.data(), static_cast<std::streamsize>(used_));
    used_ = 0;
  }
}

char* OutBuffer::Room(std::size_t n) {
  if (used_ + n > buf_.size()) Flush();
  return buf_.data() + used_;
}

void OutBuffer::Text(std::string_view s) { Bytes(s.data(), s.size()); }

void OutBuffer::Char(char c) {
  *Room(1) = c;
  ++used_;
}

void OutBuffer::Int(std::int64_t v) {
  char* p = Room(24);
  used_ += static_cast<std::size_t>(std::to_chars(p, p + 24, v).ptr - p);
}

void OutBuffer::UInt(std::uint64_t v) {
  char* p = Room(24);
  used_ += static_cast<std::size_t>(std::to_chars(p, p + 24, v).ptr - p);
}

void OutBuffer::Double(double v) {
  char* p = Room(32);
  // Shortest representation that reads back to the same double.
  used_ += static_cast<std::size_t>(std::to_chars(p, p + 32, v).ptr - p);
}

void OutBuffer::Bytes(const void* data, std::size_t n) {
  if (n > buf_.size() / 4) {
    Flush();
    out_.write(static_cast<const char*>(data), static_cast<std::streamsize>(n));
    return;
  }
  std::memcpy(Room(n), data, n);
  used_ += n;
}

Status OutBuffer::Finish() {
  Flush();
  out_.flush();
  if (!out_) return Internal("output stream failed");
  return {};
}

}  // namespace hexmesh::io::internal
