#pragma once
/// Typed errors of grasp-ml. The library throws these and never exits; the
/// executable's main() is the one place that turns them into a message
/// (`grasp-ml <verb>: error: ...`) and an exit code.
#include <stdexcept>
#include <string>

namespace graspml {

/// Exit codes of every grasp-ml command.
inline constexpr int kExitOk = 0;
inline constexpr int kExitData = 1;   ///< data, model format, I/O or runtime error
inline constexpr int kExitUsage = 2;  ///< bad options or parameters

/// Base of all grasp-ml errors; `exit_code()` says how main() reports it.
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what) : std::runtime_error(what) {}
  virtual int exit_code() const { return kExitData; }
};

/// The caller asked for something impossible (unknown name, bad parameter).
class UsageError : public Error {
 public:
  explicit UsageError(const std::string& what) : Error(what) {}
  int exit_code() const override { return kExitUsage; }
};

/// Input data are malformed. `where` names the file and the line, row or HDF5
/// path, e.g. "grasps.csv:17" or "grasps.h5:/samples/time".
class DataError : public Error {
 public:
  DataError(const std::string& where, const std::string& what)
      : Error(where.empty() ? what : where + ": " + what), where_(where), detail_(what) {}
  const std::string& where() const { return where_; }
  const std::string& detail() const { return detail_; }

 private:
  std::string where_;
  std::string detail_;
};

/// A file of a known kind but of an unknown or newer format version, or of
/// another kind than expected.
class FormatError : public DataError {
 public:
  using DataError::DataError;
};

/// The operating system refused (open, write, rename, disk full).
class IoError : public Error {
 public:
  explicit IoError(const std::string& what) : Error(what) {}
};

}  // namespace graspml
