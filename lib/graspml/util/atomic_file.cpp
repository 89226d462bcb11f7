#include "graspml/util/atomic_file.hpp"

#include <fcntl.h>
#include <stdio.h>
#include <sys/file.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <iostream>
#include <iterator>
#include <sstream>

#include "graspml/util/error.hpp"

namespace graspml::util {
namespace fs = std::filesystem;

namespace {
std::atomic<unsigned> g_counter{0};

std::string make_temp_name(const std::string& target) {
  if (target == "-") {
    auto dir = fs::temp_directory_path();
    return (dir / ("grasp-ml-stdout." + std::to_string(::getpid()) + "." +
                   std::to_string(g_counter++) + ".tmp"))
        .string();
  }
  fs::path p(target);
  fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  return (dir / ("." + p.filename().string() + ".tmp." + std::to_string(::getpid()) + "." +
                 std::to_string(g_counter++)))
      .string();
}
}  // namespace

AtomicOutput::AtomicOutput(std::string target) : target_(std::move(target)) {
  if (target_.empty()) throw UsageError("empty output path");
  if (target_ != "-") {
    fs::path p(target_);
    fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
    std::error_code ec;
    if (!fs::is_directory(dir, ec))
      throw IoError(target_ + ": cannot write: folder '" + dir.string() + "' does not exist");
    if (fs::is_directory(p, ec)) throw IoError(target_ + ": cannot write: is a folder");
  }
  temp_ = make_temp_name(target_);
}

AtomicOutput::~AtomicOutput() {
  if (!done_) discard();
}

void AtomicOutput::discard() {
  std::error_code ec;
  fs::remove(temp_, ec);
  done_ = true;
}

void fsync_path(const std::string& path) {
  int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return;
  ::fsync(fd);
  ::close(fd);
}

void fsync_parent(const std::string& path) {
  fs::path p(path);
  fsync_path(p.has_parent_path() ? p.parent_path().string() : ".");
}

void exchange_files(const std::string& a, const std::string& b) {
  if (::renameat2(AT_FDCWD, a.c_str(), AT_FDCWD, b.c_str(), RENAME_EXCHANGE) == 0) return;
  if (errno != EINVAL && errno != ENOSYS && errno != ENOTSUP && errno != EOPNOTSUPP)
    throw IoError(b + ": cannot replace it by " + a + ": " + std::strerror(errno));
  const std::string keep = a + ".old";
  std::error_code ec;
  fs::remove(keep, ec);
  if (::link(b.c_str(), keep.c_str()) != 0)
    throw IoError(b + ": cannot keep a second name for it while replacing it (" + std::strerror(errno) + ")");
  if (std::rename(a.c_str(), b.c_str()) != 0) {
    const int err = errno;
    fs::remove(keep, ec);
    throw IoError(b + ": cannot replace it by " + a + ": " + std::strerror(err));
  }
  if (std::rename(keep.c_str(), a.c_str()) != 0)
    throw IoError(a + ": cannot rename " + keep + " to it: " + std::strerror(errno));
}

FileLock::FileLock(const std::string& path, const std::string& what_holds_it) {
  fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd_ < 0) throw IoError(path + ": cannot open to lock it: " + std::strerror(errno));
  if (::flock(fd_, LOCK_EX | LOCK_NB) == 0) return;
  const int err = errno;
  if (err == ENOSYS || err == ENOLCK || err == ENOTSUP) return;  // no flock here: go on unlocked
  ::close(fd_);
  fd_ = -1;
  if (err == EWOULDBLOCK)
    throw IoError(path + ": in use by another program (" + what_holds_it + ")");
  throw IoError(path + ": cannot lock: " + std::strerror(err));
}

FileLock::~FileLock() {
  if (fd_ >= 0) ::close(fd_);
}

FileLock& FileLock::operator=(FileLock&& o) noexcept {
  if (this != &o) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = o.fd_;
    o.fd_ = -1;
  }
  return *this;
}

void AtomicOutput::commit() {
  if (done_) throw Error("AtomicOutput::commit called twice for " + target_);
  if (is_stdout()) {
    std::ifstream in(temp_, std::ios::binary);
    if (!in) throw IoError("cannot read temporary output " + temp_);
    std::cout << in.rdbuf();
    std::cout.flush();
    if (!std::cout) throw IoError("cannot write to stdout");
    discard();
    return;
  }
  fsync_path(temp_);
  if (std::rename(temp_.c_str(), target_.c_str()) != 0) {
    const int err = errno;
    discard();
    throw IoError(target_ + ": cannot rename temporary file into place: " + std::strerror(err));
  }
  fsync_parent(target_);
  done_ = true;
}

void write_text_atomic(const std::string& path, const std::string& text) {
  if (path == "-") {
    std::cout << text;
    std::cout.flush();
    return;
  }
  AtomicOutput out(path);
  {
    std::ofstream f(out.temp_path(), std::ios::binary);
    if (!f) throw IoError(path + ": cannot create file");
    f << text;
    f.flush();
    if (!f) throw IoError(path + ": write failed (disk full?)");
  }
  out.commit();
}

std::string read_text(const std::string& path) {
  if (path == "-") {
    std::ostringstream ss;
    ss << std::cin.rdbuf();
    return ss.str();
  }
  std::error_code ec;
  if (fs::is_directory(path, ec)) throw IoError(path + ": is a folder, expected a file");
  std::ifstream f(path, std::ios::binary);
  if (!f) throw IoError(path + ": cannot open: " + std::strerror(errno));
  return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

}  // namespace graspml::util
