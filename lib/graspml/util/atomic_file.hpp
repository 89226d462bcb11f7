#pragma once
/// Output files are written to a temporary file in the target folder and
/// renamed into place, so an interrupted or failed command never leaves a
/// half-written file behind.
#include <filesystem>
#include <string>

namespace graspml::util {

/// A temporary path beside `target` that becomes `target` on commit() and is
/// removed by the destructor otherwise. `target` "-" means stdout: the caller
/// writes to temp_path() and commit() copies it to stdout.
class AtomicOutput {
 public:
  explicit AtomicOutput(std::string target);
  ~AtomicOutput();
  AtomicOutput(const AtomicOutput&) = delete;
  AtomicOutput& operator=(const AtomicOutput&) = delete;

  const std::string& temp_path() const { return temp_; }
  const std::string& target() const { return target_; }
  bool is_stdout() const { return target_ == "-"; }
  /// fsync the temporary file, rename it over the target and fsync the folder.
  void commit();
  /// Remove the temporary file now (also done by the destructor).
  void discard();

 private:
  std::string target_;
  std::string temp_;
  bool done_ = false;
};

/// Write `text` to `path` atomically ("-" writes to stdout).
void write_text_atomic(const std::string& path, const std::string& text);
/// Read a whole file ("-" reads stdin); IoError naming the file if it cannot.
std::string read_text(const std::string& path);
/// fsync a file or folder by path (best effort on folders).
void fsync_path(const std::string& path);
/// fsync the folder that holds `path` (makes a rename in it durable).
void fsync_parent(const std::string& path);

/// Swap the files named `a` and `b` (both exist, in one folder). Atomic
/// (renameat2 RENAME_EXCHANGE) where the file system has it; elsewhere a hard
/// link and two renames, during which `b` always names one of the two files
/// (old, then new), so `b` is replaced atomically either way.
void exchange_files(const std::string& a, const std::string& b);

/// An exclusive advisory lock (flock) on the file at `path`, held until
/// destruction. It belongs to the file, not the name, so it stays with the
/// file through renames. HDF5 takes the same kind of lock (shared to read,
/// exclusive to write), so other HDF5 programs see the file as being written.
/// Throws IoError if another process holds a lock on it; on file systems
/// without flock the lock is skipped, as HDF5 does.
class FileLock {
 public:
  FileLock() = default;
  explicit FileLock(const std::string& path, const std::string& what_holds_it);
  ~FileLock();
  FileLock(FileLock&& o) noexcept : fd_(o.fd_) { o.fd_ = -1; }
  FileLock& operator=(FileLock&& o) noexcept;
  FileLock(const FileLock&) = delete;
  FileLock& operator=(const FileLock&) = delete;

 private:
  int fd_ = -1;
};

}  // namespace graspml::util
