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

}  // namespace graspml::util
