#pragma once
/// Run a piece of work in a forked child process, so that a crash or an
/// endless loop inside it cannot take the calling process down. grasp-ml uses
/// it to let libhdf5 parse an untrusted file's structure before the reader
/// touches it in-process (data/hdf5_preflight.hpp): Debian's libhdf5 1.10.8
/// crashes and hangs on some corrupt files (tests/fuzz/known-libhdf5/), which
/// grasp-ml cannot fix, but can contain.
#include <chrono>
#include <functional>
#include <string>

namespace graspml::util {

struct IsolatedOutcome {
  enum class Kind {
    Finished,   ///< the work returned normally
    Threw,      ///< the work threw; `message` is its what()
    Crashed,    ///< the child was killed by a signal (`signal`) or exited without reporting
    TimedOut,   ///< the child ran longer than the timeout and was killed
    NotRun,     ///< fork() failed; `message` says why
  };
  Kind kind = Kind::Finished;
  int signal = 0;
  std::string message;
};

/// Fork; in the child run `work` and report how it ended through a pipe, then
/// _exit without running exit handlers or flushing inherited streams (the
/// parent's open files are never touched by the child). The parent waits at
/// most `timeout`, then kills the child. Fatal-signal handlers installed by
/// the parent (sanitizers, libFuzzer) are reset in the child, so its crash is
/// reported here instead of ending the parent's run.
IsolatedOutcome run_isolated(const std::function<void()>& work, std::chrono::milliseconds timeout);

/// "SIGSEGV (segmentation fault)" for 11, etc.
std::string signal_description(int signal);

}  // namespace graspml::util
