#include "graspml/util/isolate.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <exception>

#if defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(undefined_behavior_sanitizer)
#define GRASPML_HAVE_SANITIZER_API 1
#endif
#endif
#if !defined(GRASPML_HAVE_SANITIZER_API) && (defined(__SANITIZE_ADDRESS__))
#define GRASPML_HAVE_SANITIZER_API 1
#endif
#ifdef GRASPML_HAVE_SANITIZER_API
#include <sanitizer/common_interface_defs.h>
#endif

namespace graspml::util {

namespace {

void write_all(int fd, const char* p, std::size_t n) {
  while (n > 0) {
    ssize_t w = ::write(fd, p, n);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) return;
    p += w;
    n -= static_cast<std::size_t>(w);
  }
}

[[noreturn]] void child_main(int fd, const std::function<void()>& work) {
  // A crash in the child must end the child only: restore the default action
  // of the fatal signals (libFuzzer and the sanitizers install handlers that
  // would write a crash report for the parent's input and end the run).
  for (int s : {SIGSEGV, SIGBUS, SIGABRT, SIGFPE, SIGILL, SIGALRM, SIGTERM, SIGINT})
    ::signal(s, SIG_DFL);
#ifdef GRASPML_HAVE_SANITIZER_API
  __sanitizer_set_death_callback(nullptr);
#endif
  char tag = 'F';
  std::string msg;
  try {
    work();
  } catch (const std::exception& e) {
    tag = 'T';
    msg = e.what();
  } catch (...) {
    tag = 'T';
    msg = "unknown exception";
  }
  write_all(fd, &tag, 1);
  write_all(fd, msg.data(), msg.size());
  // The raw system call, not _exit(): sanitizers intercept _exit to run a
  // leak check, which is slow in a big child and would report the parent's
  // live allocations as the child's.
  ::syscall(SYS_exit_group, 0);
  __builtin_unreachable();
}

}  // namespace

std::string signal_description(int s) {
  const char* name = nullptr;
  switch (s) {
    case SIGSEGV: name = "SIGSEGV"; break;
    case SIGBUS: name = "SIGBUS"; break;
    case SIGABRT: name = "SIGABRT"; break;
    case SIGFPE: name = "SIGFPE"; break;
    case SIGILL: name = "SIGILL"; break;
    case SIGKILL: name = "SIGKILL"; break;
    default: break;
  }
  std::string d = name ? std::string(name) : "signal " + std::to_string(s);
  const char* text = ::strsignal(s);
  if (text) d += std::string(" (") + text + ")";
  return d;
}

IsolatedOutcome run_isolated(const std::function<void()>& work, std::chrono::milliseconds timeout) {
  IsolatedOutcome out;
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) {
    out.kind = IsolatedOutcome::Kind::NotRun;
    out.message = std::string("pipe: ") + std::strerror(errno);
    return out;
  }
  pid_t pid = ::fork();
  if (pid < 0) {
    out.kind = IsolatedOutcome::Kind::NotRun;
    out.message = std::string("fork: ") + std::strerror(errno);
    ::close(fds[0]);
    ::close(fds[1]);
    return out;
  }
  if (pid == 0) {
    ::close(fds[0]);
    child_main(fds[1], work);
  }
  ::close(fds[1]);

  std::string report;
  bool timed_out = false;
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  char buf[4096];
  for (;;) {
    const auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now()).count();
    if (left <= 0) {
      timed_out = true;
      break;
    }
    pollfd p{fds[0], POLLIN, 0};
    int r = ::poll(&p, 1, static_cast<int>(std::min<long long>(left, 1000)));
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) continue;
    ssize_t n = ::read(fds[0], buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;  // EOF: the child exited (or closed the pipe)
    report.append(buf, static_cast<std::size_t>(n));
  }
  ::close(fds[0]);
  if (timed_out) ::kill(pid, SIGKILL);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (timed_out) {
    out.kind = IsolatedOutcome::Kind::TimedOut;
    return out;
  }
  if (WIFSIGNALED(status)) {
    out.kind = IsolatedOutcome::Kind::Crashed;
    out.signal = WTERMSIG(status);
    return out;
  }
  if (report.empty() || (WIFEXITED(status) && WEXITSTATUS(status) != 0)) {
    // Exited without reporting: a sanitizer's death path, or exit() called
    // inside the work.
    out.kind = IsolatedOutcome::Kind::Crashed;
    out.message = WIFEXITED(status) ? "exited with status " + std::to_string(WEXITSTATUS(status)) : "";
    return out;
  }
  out.kind = report[0] == 'F' ? IsolatedOutcome::Kind::Finished : IsolatedOutcome::Kind::Threw;
  out.message = report.substr(1);
  return out;
}

}  // namespace graspml::util
