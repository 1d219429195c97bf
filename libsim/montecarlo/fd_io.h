// seedsim::montecarlo: whole-buffer reads and writes on a pipe or socket
// between the runner (or the worst-case simulator) and its forked children.
// Internal header (not installed). Retries on EINTR; false on EOF or error.
// A write to a reader that is gone raises SIGPIPE: only children write with
// these (the parent writes requests with MSG_NOSIGNAL, runner.cc).
#pragma once

#include <unistd.h>

#include <cerrno>
#include <cstddef>

namespace seedsim::montecarlo {

inline bool WriteAll(int fd, const void* data, std::size_t n) {
  const char* p = static_cast<const char*>(data);
  while (n > 0) {
    const ssize_t w = ::write(fd, p, n);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) return false;
    p += w;
    n -= std::size_t(w);
  }
  return true;
}

inline bool ReadAll(int fd, void* data, std::size_t n) {
  char* p = static_cast<char*>(data);
  while (n > 0) {
    const ssize_t r = ::read(fd, p, n);
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) return false;
    p += r;
    n -= std::size_t(r);
  }
  return true;
}

}  // namespace seedsim::montecarlo
