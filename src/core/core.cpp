#include "segcat/core.hpp"
#include "segcat/json_text.hpp"

#include <algorithm>
#include <cstdint>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <iostream>

namespace segcat {

Intrinsics Intrinsics::scaled(int new_width, int new_height) const {
  const double sx = static_cast<double>(new_width) / width;
  const double sy = static_cast<double>(new_height) / height;
  // Pixel centres: a principal point at (w-1)/2 stays in the centre.
  return {fx * sx, fy * sy, (cx + 0.5) * sx - 0.5, (cy + 0.5) * sy - 0.5, new_width, new_height};
}

Error::Error(std::string file, std::string reason)
    : std::runtime_error(file.empty() ? reason : file + ": " + reason),
      file_(std::move(file)),
      reason_(std::move(reason)) {}

std::string toJsonText(const nlohmann::json& j, int indent) {
  return j.dump(indent, ' ', false, nlohmann::json::error_handler_t::replace);
}

void warn(const std::string& message) {
  std::cerr << "segcat: warning: " << message << '\n';
}

namespace {

// Why a file of this mode is not read, or "" for a regular file.
std::string notRegularReason(mode_t mode, const std::string& what) {
  if (S_ISREG(mode)) return {};
  if (S_ISDIR(mode)) return "is a folder, expected a " + what;
  if (S_ISFIFO(mode)) return "is a FIFO (named pipe), expected a regular " + what;
  if (S_ISCHR(mode) || S_ISBLK(mode)) return "is a device, expected a regular " + what;
  if (S_ISSOCK(mode)) return "is a socket, expected a regular " + what;
  return "is not a regular file, expected a " + what;
}

}  // namespace

void requireRegularFile(const std::string& path, const std::string& what) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    throw Error(path, errno == ENOENT ? "no such " + what
                                      : "cannot read the " + what + ": " + std::strerror(errno));
  }
  if (const std::string reason = notRegularReason(st.st_mode, what); !reason.empty()) {
    throw Error(path, reason);
  }
}

namespace {

// Opens a regular file for reading without ever blocking; Error otherwise.
int openRegularFile(const std::string& path, const std::string& what) {
  requireRegularFile(path, what);
  // O_NONBLOCK: a FIFO put in the file's place after the check must not block the open.
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) throw Error(path, "cannot open the " + what + ": " + std::strerror(errno));
  struct stat st {};
  std::string reason;
  if (::fstat(fd, &st) != 0) {
    reason = std::string("cannot read: ") + std::strerror(errno);
  } else {
    reason = notRegularReason(st.st_mode, what);
  }
  if (!reason.empty()) {
    ::close(fd);
    throw Error(path, reason);
  }
  return fd;
}

// read() that retries on EINTR; throws Error(path) on a read error.
std::size_t readSome(int fd, char* data, std::size_t size, const std::string& path) {
  for (;;) {
    const ssize_t n = ::read(fd, data, size);
    if (n >= 0) return static_cast<std::size_t>(n);
    if (errno != EINTR) throw Error(path, "read error: " + std::string(std::strerror(errno)));
  }
}

}  // namespace

LineReader::LineReader(std::string path, std::size_t max_line_bytes, const std::string& what)
    : path_(std::move(path)), max_line_(max_line_bytes), fd_(openRegularFile(path_, what)) {}

LineReader::~LineReader() {
  ::close(fd_);
}

bool LineReader::fill() {
  if (eof_) return false;
  if (begin_ > 0) {
    buffer_.erase(0, begin_);
    begin_ = 0;
  }
  const std::size_t old = buffer_.size();
  buffer_.resize(old + (64u << 10));
  const std::size_t n = readSome(fd_, buffer_.data() + old, buffer_.size() - old, path_);
  buffer_.resize(old + n);
  if (n == 0) eof_ = true;
  return n > 0;
}

bool LineReader::next(std::string& line) {
  std::size_t scanned = 0;  // bytes after begin_ known to hold no '\n' (fill() moves begin_ to 0)
  for (;;) {
    const std::size_t end = buffer_.find('\n', begin_ + scanned);
    if (end != std::string::npos) {
      if (end - begin_ > max_line_) break;
      line.assign(buffer_, begin_, end - begin_);
      begin_ = end + 1;
      ++line_number_;
      return true;
    }
    scanned = buffer_.size() - begin_;
    if (scanned > max_line_) break;
    if (!fill()) {
      if (begin_ == buffer_.size()) return false;
      line.assign(buffer_, begin_, std::string::npos);  // a last line without '\n'
      begin_ = buffer_.size();
      ++line_number_;
      return true;
    }
  }
  throw Error(path_, "line " + std::to_string(line_number_ + 1) + " is longer than " +
                         byteSize(max_line_) + " (docs/reliability.md)");
}

std::string byteSize(std::size_t bytes) {
  if (bytes >= (1u << 20) && bytes % (1u << 20) == 0) return std::to_string(bytes >> 20) + " MiB";
  if (bytes >= (1u << 10) && bytes % (1u << 10) == 0) return std::to_string(bytes >> 10) + " KiB";
  return std::to_string(bytes) + " bytes";
}

std::string readInputFile(const std::string& path, std::size_t max_bytes, const std::string& what) {
  const int fd = openRegularFile(path, what);
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0) throw Error(path, std::string("cannot read: ") + std::strerror(errno));
  const auto limitError = [&] {
    return Error(path, "larger than the " + byteSize(max_bytes) + " a " + what +
                           " may be (docs/reliability.md)");
  };
  if (static_cast<std::uint64_t>(st.st_size) > max_bytes) throw limitError();
  std::string text;
  text.resize(static_cast<std::size_t>(st.st_size));
  std::size_t used = 0;
  for (;;) {
    if (used == text.size()) {
      if (text.size() > max_bytes) throw limitError();  // grew while being read
      text.resize(std::min(max_bytes + 1, text.size() + 4096));
    }
    const std::size_t n = readSome(fd, text.data() + used, text.size() - used, path);
    if (n == 0) break;
    used += n;
  }
  if (used > max_bytes) throw limitError();
  text.resize(used);
  return text;
}

}  // namespace segcat
