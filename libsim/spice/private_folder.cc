#include "spice/private_folder.h"

#include <fcntl.h>
#include <pwd.h>
#include <sched.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <system_error>
#include <thread>
#include <vector>

#include "base/user_env.h"

namespace seedsim::spice {

namespace {

[[noreturn]] void Fail(const std::string& what) { throw std::system_error(errno, std::generic_category(), what); }

std::string TempBase() {
  const std::string env = base::UserEnv("TMPDIR");
  std::string base = !env.empty() && env[0] == '/' ? env : "/tmp";
  while (base.size() > 1 && base.back() == '/') base.pop_back();
  return base;
}

void WriteAll(int fd, const char* data, std::size_t n, const std::string& what) {
  while (n > 0) {
    const ssize_t w = ::write(fd, data, n);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) Fail(what);
    data += w;
    n -= std::size_t(w);
  }
}

}  // namespace

PrivateFolder::PrivateFolder(const std::string& prefix) {
  std::string templ = TempBase() + "/" + prefix + "-XXXXXX";
  std::vector<char> buf(templ.begin(), templ.end());
  buf.push_back('\0');
  if (!::mkdtemp(buf.data())) Fail("cannot make a private folder " + templ);
  path_ = buf.data();
}

PrivateFolder::~PrivateFolder() {
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);  // does not follow symlinks; a mapped library stays valid
}

std::string PrivateFolder::NewFile(const std::string& name, int* fd) {
  if (name.empty() || name.find('/') != std::string::npos || name == "." || name == "..")
    throw std::system_error(std::make_error_code(std::errc::invalid_argument), "bad file name " + name);
  const std::string p = path_ + "/" + name;
  *fd = ::open(p.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0600);
  if (*fd < 0) Fail("cannot create " + p);
  return p;
}

std::string PrivateFolder::WriteFile(const std::string& name, const std::string& bytes) {
  int fd = -1;
  const std::string p = NewFile(name, &fd);
  try {
    WriteAll(fd, bytes.data(), bytes.size(), "cannot write " + p);
  } catch (...) {
    ::close(fd);
    throw;
  }
  if (::close(fd) != 0) Fail("cannot write " + p);
  return p;
}

std::string PrivateFolder::CopyFile(const std::string& name, const std::string& source) {
  const int in = ::open(source.c_str(), O_RDONLY | O_CLOEXEC);
  if (in < 0) Fail("cannot open " + source);
  int out = -1;
  std::string p;
  try {
    p = NewFile(name, &out);
    std::vector<char> buf(1 << 20);
    for (;;) {
      const ssize_t r = ::read(in, buf.data(), buf.size());
      if (r < 0 && errno == EINTR) continue;
      if (r < 0) Fail("cannot read " + source);
      if (r == 0) break;
      WriteAll(out, buf.data(), std::size_t(r), "cannot write " + p);
    }
  } catch (...) {
    ::close(in);
    if (out >= 0) ::close(out);
    throw;
  }
  ::close(in);
  if (::close(out) != 0) Fail("cannot write " + p);
  return p;
}

void RunInFolder(const std::string& folder, const std::function<void()>& fn) {
  std::exception_ptr error;
  std::thread helper([&] {
    try {
#ifdef __linux__
      if (::unshare(CLONE_FS) != 0) Fail("unshare(CLONE_FS)");
      if (::chdir(folder.c_str()) != 0) Fail("cannot enter " + folder);
#else
      throw std::system_error(std::make_error_code(std::errc::not_supported),
                              "RunInFolder needs Linux (unshare CLONE_FS)");
#endif
      fn();
    } catch (...) {
      error = std::current_exception();
    }
  });
  helper.join();
  if (error) std::rethrow_exception(error);
}

std::string UserInitFile() {
  if (::access(".spiceinit", F_OK) == 0) return "./.spiceinit";
  const struct passwd* pw = ::getpwuid(::getuid());
  if (pw && pw->pw_dir) {
    const std::string home = std::string(pw->pw_dir) + "/.spiceinit";
    if (::access(home.c_str(), F_OK) == 0) return home;
  }
  return "";
}

}  // namespace seedsim::spice
