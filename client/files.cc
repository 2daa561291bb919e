#include "client/files.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstring>

namespace hexmesh::cli {
namespace {

std::string ErrnoText(int err) { return std::strerror(err); }

Error CannotWrite(const std::string& path, const std::string& why) {
  return Internal("cannot write '" + path + "': " + why);
}

std::string DirectoryOf(const std::string& path) {
  const std::size_t slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  if (slash == 0) return "/";
  return path.substr(0, slash);
}

}  // namespace

std::string ResolveBeside(const std::string& base_file, const std::string& path) {
  if (path.empty() || path.front() == '/') return path;
  if (base_file.find('/') == std::string::npos) return path;
  const std::string dir = DirectoryOf(base_file);
  return dir == "/" ? "/" + path : dir + "/" + path;
}

Result<std::string> ReadWholeFile(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) return InvalidArgument("cannot read '" + path + "': " + ErrnoText(errno));
  std::string out;
  char buffer[1 << 16];
  for (;;) {
    const std::size_t n = std::fread(buffer, 1, sizeof buffer, f);
    out.append(buffer, n);
    if (n < sizeof buffer) break;
  }
  const bool failed = std::ferror(f) != 0;
  const int err = errno;
  std::fclose(f);
  if (failed) return InvalidArgument("cannot read '" + path + "': " + ErrnoText(err));
  return out;
}

Status WriteFileAtomic(const std::string& path, std::string_view contents) {
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
  if (fd < 0) return CannotWrite(path, ErrnoText(errno));
  const char* p = contents.data();
  std::size_t left = contents.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      const int err = errno;
      ::close(fd);
      ::unlink(tmp.c_str());
      return CannotWrite(path, ErrnoText(err));
    }
    p += n;
    left -= static_cast<std::size_t>(n);
  }
  if (::close(fd) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    return CannotWrite(path, ErrnoText(err));
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    return CannotWrite(path, ErrnoText(err));
  }
  return {};
}

Status CheckWritable(const std::string& path) {
  if (path.empty()) return CannotWrite(path, "empty file name");
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode)) return CannotWrite(path, "is a directory");
  const std::string dir = DirectoryOf(path);
  if (::stat(dir.c_str(), &st) != 0) return CannotWrite(path, "directory '" + dir + "': " + ErrnoText(errno));
  if (!S_ISDIR(st.st_mode)) return CannotWrite(path, "'" + dir + "' is not a directory");
  if (::access(dir.c_str(), W_OK | X_OK) != 0) return CannotWrite(path, "directory '" + dir + "': " + ErrnoText(errno));
  return {};
}

std::string Extension(const std::string& path) {
  const std::size_t slash = path.find_last_of('/');
  const std::size_t dot = path.find_last_of('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
  std::string ext = path.substr(dot);
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

}  // namespace hexmesh::cli
