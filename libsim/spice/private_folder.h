// seedsim::spice — where an engine's library copy lives and where ngspice
// starts, so that neither can be chosen by someone else.
//
// PrivateFolder: a folder made with mkdtemp (a random name, mode 0700, owned
// by this process) under $TMPDIR (else /tmp); its files are created with
// O_CREAT | O_EXCL | O_NOFOLLOW, so a planted file or symlink makes the
// creation fail instead of being written through. The folder and what was
// written into it are removed by the destructor.
//
// RunInFolder: runs a function on a helper thread whose working folder is the
// given one. The helper calls unshare(CLONE_FS) first, so its chdir changes
// neither the process's working folder nor any other thread's (Linux only;
// elsewhere RunInFolder refuses).
//
// Why (issue 25): libngspice 39.3's ngSpice_Init sources "./.spiceinit" if it
// exists in the working folder, else "<home from getpwuid>/.spiceinit" (not
// $HOME, and no environment variable or API of 39.3 turns this off). The
// engine therefore calls ngSpice_Init with RunInFolder inside its
// PrivateFolder, which holds an empty ".spiceinit" written by seedsim: that one
// is found first and the user's home is never looked at. The system "spinit"
// (from the ngspice installation, or $SPICE_LIB_DIR/$SPICE_SCRIPTS) is still
// read, like every other part of the installation and environment.
//
// Ownership/thread-safety: a PrivateFolder is owned by one thread at a time;
// different PrivateFolders are independent. RunInFolder is thread-safe.
#pragma once

#include <functional>
#include <string>

namespace seedsim::spice {

class PrivateFolder {
 public:
  // Throws std::system_error when the folder cannot be made.
  explicit PrivateFolder(const std::string& prefix);
  ~PrivateFolder();
  PrivateFolder(const PrivateFolder&) = delete;
  PrivateFolder& operator=(const PrivateFolder&) = delete;

  const std::string& path() const { return path_; }
  // Writes a new file `name` (a plain name, no '/') holding `bytes`, mode
  // 0600; returns its path. Throws std::system_error (also if it exists).
  std::string WriteFile(const std::string& name, const std::string& bytes);
  // Copies the file `source` into a new file `name`, mode 0600; returns its
  // path. Throws std::system_error.
  std::string CopyFile(const std::string& name, const std::string& source);

 private:
  std::string NewFile(const std::string& name, int* fd);
  std::string path_;
};

// Runs `fn` on a helper thread with its own working folder `folder` and
// waits for it; an exception thrown by `fn` is rethrown here. Throws
// std::system_error, without running `fn`, when the thread cannot have its
// own working folder (e.g. unshare refused by a container's seccomp policy).
void RunInFolder(const std::string& folder, const std::function<void()>& fn);

// The init file libngspice 39.3's ngSpice_Init would source from the
// process's working folder or the user's home ("./.spiceinit", else
// "<home>/.spiceinit"), or "" when there is none. For the engine's fallback
// when RunInFolder is refused: start only if this is "".
std::string UserInitFile();

}  // namespace seedsim::spice
